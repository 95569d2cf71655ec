#include "grid_interface_adhesion.h"

#include "../physics_model.h"

namespace demcal {

EffectDefinition GridInterfaceAdhesion::Definition() {
  return {"grid_interface_adhesion",
          "parallel bonds between grid and touching soil particles (clay adhering to the ribs "
          "and filling the apertures)",
          {{"strength_ratio", "-", 0.0, 0.0, 10.0,
            "soil-grid bond strengths over the clay's (sigma-bar_c, c-bar); 0 = no bonds", 3.0},
           {"bond_modulus", "Pa", 0.0, 0.0, 1e10,
            "soil-grid bond effective modulus E-bar*; 0 = the clay's (clay stuck to a rib is "
            "stiffer than clay to clay when the clay's bonds are soft)",
            1e8}},
          [](const std::vector<double>& v, PhysicsModel& model) {
            if (!(v[0] > 0)) return;  // neutral: the model stays as it was
            const int s = static_cast<int>(Group::kSoil), g = static_cast<int>(Group::kGrid);
            const PairParams& clay = model.pair[s][s];
            for (PairParams* p : {&model.pair[s][g], &model.pair[g][s]}) {
              p->bond_modulus = clay.bond_modulus;
              p->bond_inv_stiffness_ratio = clay.bond_inv_stiffness_ratio;
              p->bond_radius_multiplier = clay.bond_radius_multiplier;
              p->strength = clay.strength;
              p->strength.tensile *= v[0];
              p->strength.cohesion *= v[0];
              if (v[1] > 0) p->bond_modulus = v[1];
            }
          },
          /*geogrid_only=*/true,
          /*direct_measurement=*/""};
}

bool GridInterfaceBonded(const PhysicsModel& model) {
  const int s = static_cast<int>(Group::kSoil), g = static_cast<int>(Group::kGrid);
  return model.pair[s][g].bond_modulus > 0;
}

}  // namespace demcal
