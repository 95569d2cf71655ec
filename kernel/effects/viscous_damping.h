// Viscous contact damping: a dashpot beside the normal spring of touching
// pairs, F = -c v_n with c = 2 beta sqrt(m_eff kn), m_eff = m1 m2 / (m1 + m2)
// — the rate dependence that local (non-viscous) damping lacks. A two-sphere
// collision then rebounds with restitution e = exp(-pi beta / sqrt(1 -
// beta^2)). Neutral beta = 0.
#pragma once
#include <cmath>

#include "effect.h"

namespace demcal {

EffectDefinition ViscousDampingDefinition();

// Dashpot coefficient [N s/m] of a pair for critical-damping ratio beta.
inline double ViscousDashpot(double beta, double m1, double m2, double kn) {
  return 2.0 * beta * std::sqrt(m1 * m2 / (m1 + m2) * kn);
}

}  // namespace demcal
