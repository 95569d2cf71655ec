#include "bond_strength_scatter.h"

#include "../physics_model.h"

namespace demcal {

EffectDefinition BondStrengthScatter::Definition() {
  return {"bond_strength_scatter",
          "Weibull-distributed strengths of the clay's bonds (mean kept): weak bonds break "
          "first, so damage starts earlier and spreads",
          {{"coefficient_of_variation", "-", 0.0, 0.0, 1.0,
            "coefficient of variation of the strength factor (0.52: Weibull modulus m = 2, "
            "0.23: m = 5, 1: m = 1); 0 = all bonds equal",
            0.3}},
          [](const std::vector<double>& v, PhysicsModel& model) {
            const int s = static_cast<int>(Group::kSoil);
            BondStrengthScatter::Params& p = Coeffs<BondStrengthScatter>(model.pair[s][s]);
            p.weibull_modulus = WeibullModulusForCv(v[0]);
            if (p.weibull_modulus > 0) {
              p.inv_modulus = 1.0 / p.weibull_modulus;
              p.gamma = std::tgamma(1.0 + p.inv_modulus);
            }
          },
          /*geogrid_only=*/false,
          /*direct_measurement=*/""};
}

double WeibullModulusForCv(double cv) {
  if (!(cv > 0)) return 0;
  auto cv_of = [](double m) {
    const double g1 = std::tgamma(1 + 1 / m);
    return std::sqrt(std::tgamma(1 + 2 / m) / (g1 * g1) - 1);
  };
  // cv falls monotonically with m; bisection in log m over [1, 1e5].
  double lo = 0, hi = std::log(1e5);
  for (int k = 0; k < 200 && hi - lo > 1e-14; ++k) {
    const double mid = 0.5 * (lo + hi);
    (cv_of(std::exp(mid)) > cv ? lo : hi) = mid;
  }
  return std::exp(0.5 * (lo + hi));
}

}  // namespace demcal
