#include "rolling_resistance.h"

#include "../physics_model.h"

namespace demcal {

EffectDefinition RollingResistance::Definition() {
  return {"rolling_resistance",
          "rolling moment resisting relative rotation of touching particles "
          "(PFC rrlinear, kr = ks R^2, |Mr| <= mu_r R Fn)",
          {{"friction", "-", 0.0, 0.0, 1.0, "rolling friction coefficient mu_r", 0.1}},
          [](const std::vector<double>& v, PhysicsModel& model) {
            for (auto& row : model.pair)
              for (auto& p : row) Coeffs<RollingResistance>(p).friction = v[0];
          },
          /*geogrid_only=*/false,
          /*direct_measurement=*/""};
}

}  // namespace demcal
