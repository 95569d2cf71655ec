#include "undrained_pore_pressure.h"

#include "../physics_model.h"

namespace demcal {

EffectDefinition UndrainedPorePressure::Definition() {
  return {"undrained_pore_pressure",
          "consolidated-undrained shear: pore pressure u = (K_w / n) eps_v from the volume "
          "change lowers the effective confining stress to sigma3 - u",
          {{"fluid_modulus_over_porosity", "Pa", 0.0, 0.0, 1e9,
            "K_w / n of the pore fluid (partly saturated clay: far below water's 2.2 GPa / n); "
            "0 = drained",
            3e6}},
          [](const std::vector<double>& v, PhysicsModel& model) {
            BoundaryCoeffs<UndrainedPorePressure>(model).fluid_modulus_over_porosity = v[0];
          },
          /*geogrid_only=*/false,
          /*direct_measurement=*/""};
}

}  // namespace demcal
