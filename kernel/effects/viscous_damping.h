// Viscous contact damping: a dashpot beside the normal spring of touching
// pairs, F = -c v_n with c = 2 beta sqrt(m_eff kn), m_eff = m1 m2 / (m1 + m2)
// — the rate dependence that local (non-viscous) damping lacks. A two-sphere
// collision then rebounds with restitution e = exp(-pi beta / sqrt(1 -
// beta^2)). Neutral beta = 0.
#pragma once
#include <cmath>

#include "../energy_ledger.h"
#include "../pair_kinematics.h"
#include "effect_definition.h"
#include "pair_effect.h"

namespace demcal {

// Dashpot coefficient [N s/m] of a pair for critical-damping ratio beta.
inline double ViscousDashpot(double beta, double m1, double m2, double kn) {
  return 2.0 * beta * std::sqrt(m1 * m2 / (m1 + m2) * kn);
}

struct ViscousDamping : PairEffectHooks {
  struct Params {
    double critical_ratio = 0;  // beta [-]
  };
  static EffectDefinition Definition();
  static bool Active(const Params& p) { return p.critical_ratio > 0; }

  // c v_n: tension while the pair separates (v_n > 0), c v_n^2 dissipated.
  static constexpr bool kContactTension = true;
  template <bool kEnergy>
  DEMCAL_LAW_INLINE static double ContactTension(const Params& p, const PairMotion& mo,
                                                 const PairBodies& b, double kn, double dt,
                                                 EnergyLedger* e) {
    const double c = ViscousDashpot(p.critical_ratio, b.mi, b.mj, kn);
    if constexpr (kEnergy) e->dashpot += c * mo.vn * mo.vn * dt;
    return c * mo.vn;
  }
};

}  // namespace demcal
