// Bond strength scatter: the clay's bonds are not all equally strong. Each
// soil-soil bond's strengths (sigma-bar_c and c-bar) are scaled by a factor
// drawn from a Weibull distribution of modulus m with mean 1, fixed per pair
// of particles (a hash of their tags), so no per-bond storage is needed and
// results stay deterministic. The user's parameter is the coefficient of
// variation (neutral 0 = all bonds equal): unlike m, it goes continuously to
// the neutral value, so the diagnosis can take derivatives there.
#pragma once
#include <algorithm>
#include <cmath>
#include <cstdint>

#include "../pair_kinematics.h"
#include "../parallel_bond.h"
#include "effect_definition.h"
#include "pair_effect.h"

namespace demcal {

// The Weibull modulus m whose strength factor has coefficient of variation
// cv in (0, 1]: sqrt(Gamma(1 + 2/m) / Gamma(1 + 1/m)^2 - 1) = cv (cv = 1 is
// m = 1, the exponential). Returns 0 (no scatter) for cv = 0.
double WeibullModulusForCv(double cv);

// The strength factor of the bond between particles with tags a and b
// (symmetric in a, b) for Weibull modulus m > 0: F^-1(u) / Gamma(1 + 1/m),
// given 1/m and Gamma(1 + 1/m) (constants of the run, computed once).
inline double BondStrengthFactor(uint32_t a, uint32_t b, double inv_m, double gamma) {
  uint64_t z = (static_cast<uint64_t>(std::min(a, b)) << 32) | std::max(a, b);
  z += 0x9e3779b97f4a7c15ull;  // splitmix64 finaliser
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
  z ^= z >> 31;
  const double u = (static_cast<double>(z >> 11) + 0.5) * 0x1.0p-53;  // in (0, 1)
  return std::pow(-std::log1p(-u), inv_m) / gamma;
}
inline double BondStrengthFactor(uint32_t a, uint32_t b, double m) {
  return BondStrengthFactor(a, b, 1.0 / m, std::tgamma(1.0 + 1.0 / m));
}

struct BondStrengthScatter : PairEffectHooks {
  struct Params {
    double weibull_modulus = 0;  // m; 0 = equal bonds
    // Its constants, set with the modulus so the contact loop does not
    // recompute them for every bond at every step: 1/m and Gamma(1 + 1/m).
    double inv_modulus = 0, gamma = 1;
  };
  static EffectDefinition Definition();
  static bool Active(const Params& p) { return p.weibull_modulus > 0; }

  static constexpr bool kBondStrength = true;
  DEMCAL_LAW_INLINE static void ScaleBondStrength(const Params& p, const PairBodies& b,
                                                  BondStrength& s) {
    const double f = BondStrengthFactor(b.tag_i, b.tag_j, p.inv_modulus, p.gamma);
    s.tensile *= f;
    s.cohesion *= f;
  }
};

}  // namespace demcal
