#include "viscous_damping.h"

#include "../physics_model.h"

namespace demcal {

EffectDefinition ViscousDamping::Definition() {
  return {"viscous_damping",
          "normal dashpot on every contact, c = 2 beta sqrt(m_eff kn): rate-dependent contact "
          "forces (restitution exp(-pi beta / sqrt(1 - beta^2)))",
          {{"critical_ratio", "-", 0.0, 0.0, 0.9,
            "fraction beta of critical damping of the normal contact; 0 = none", 0.3}},
          [](const std::vector<double>& v, PhysicsModel& model) {
            for (auto& row : model.pair)
              for (auto& p : row) Coeffs<ViscousDamping>(p).critical_ratio = v[0];
          },
          /*geogrid_only=*/false,
          /*direct_measurement=*/""};
}

}  // namespace demcal
