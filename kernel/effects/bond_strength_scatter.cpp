#include "bond_strength_scatter.h"

namespace demcal {

EffectDefinition BondStrengthScatterDefinition() {
  return {"bond_strength_scatter",
          "Weibull-distributed strengths of the clay's bonds (mean kept): weak bonds break "
          "first, so damage starts earlier and spreads",
          {{"weibull_modulus", "-", 0.0, 0.0, 50.0,
            "Weibull modulus m of the strength factor (m = 2: coefficient of variation 52%, "
            "m = 5: 23%); 0 = all bonds equal"}},
          [](const std::vector<double>& v, PhysicsModel& model) {
            const int s = static_cast<int>(Group::kSoil);
            model.pair[s][s].bond_weibull_modulus = v[0];
          }};
}

}  // namespace demcal
