// Rolling resistance, PFC's rrlinear: a rolling moment Mr with stiffness
// kr = ks R-bar^2 (R-bar = R1 R2 / (R1 + R2)) that resists relative bending
// rotation and slips at |Mr| = mu_r R-bar Fn. Models the rolling restraint of
// angular clay aggregates that spheres lack.
#pragma once
#include <cmath>

#include "../vec3.h"
#include "effect.h"

namespace demcal {

EffectDefinition RollingResistanceDefinition();

inline double RollingRadius(double ri, double rj) { return ri * rj / (ri + rj); }

// Increments the rolling moment on the first particle by kr * dtheta_b and
// caps it at mu_r R-bar Fn. Returns true when it slipped; *trial2 (if given)
// is |Mr|^2 before the cap.
inline bool UpdateRollingMoment(Vec3& mr, Vec3 bend_increment, double kr, double limit,
                                double* trial2 = nullptr) {
  mr += kr * bend_increment;
  const double m2 = Dot(mr, mr);
  if (trial2) *trial2 = m2;
  if (m2 > limit * limit) {
    mr = (m2 > 0 ? limit / std::sqrt(m2) : 0.0) * mr;
    return true;
  }
  return false;
}

}  // namespace demcal
