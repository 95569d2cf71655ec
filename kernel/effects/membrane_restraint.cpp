#include "membrane_restraint.h"

#include "../physics_model.h"

namespace demcal {

EffectDefinition MembraneRestraint::Definition() {
  return {"membrane_restraint",
          "the rubber membrane adds radial stress as the specimen bulges: E_m t_m (R - R0) / "
          "(R0 R), included in the recorded deviator",
          {{"modulus_thickness", "N/m", 0.0, 0.0, 5000.0,
            "membrane Young's modulus times thickness E_m t_m (latex 1.4 MPa x 0.3 mm = 420 "
            "N/m); 0 = no membrane",
            2000.0}},
          [](const std::vector<double>& v, PhysicsModel& model) {
            BoundaryCoeffs<MembraneRestraint>(model).modulus_thickness = v[0];
          },
          /*geogrid_only=*/false,
          "stretch a strip of the membrane in a tension test for E_m t_m (the modulus the "
          "membrane correction of ASTM D4767 uses) and set [effects.membrane_restraint] "
          "modulus_thickness in the params file"};
}

}  // namespace demcal
