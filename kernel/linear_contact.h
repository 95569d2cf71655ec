// PFC linear contact model with the deformability method: kn = A E*/L,
// ks = kn/kappa*, Coulomb slip, no tension. A small inline evaluator called
// from the one contact loop in dem_system.cpp.
#pragma once
#include <algorithm>
#include <cmath>

#include "vec3.h"

namespace demcal {

// Ball-ball: A = pi min(R1,R2)^2, L = R1 + R2. Through the reciprocal of L,
// which the bond's stiffness shares (one division per pair, not two, where
// both are inlined into the contact loop).
inline double LinearNormalStiffness(double ri, double rj, double modulus) {
  const double r = std::min(ri, rj);
  return (M_PI * r * r * modulus) * (1.0 / (ri + rj));
}

// Ball-wall: A = pi R^2, L = R.
inline double WallNormalStiffness(double r, double modulus) { return M_PI * r * modulus; }

// Normal force magnitude (compression positive, zero when separated) and the
// incremental shear force `fs` (force on the first body, in the tangent
// plane), capped at mu*Fn. Returns Fn; sets *sliding when the cap was hit,
// and *trial2 (if given) to |Fs|^2 before the cap: the slip dissipates
// (trial2 - |Fs|^2) / (2 ks), the energy the return to the cap removes.
inline double EvaluateLinearContact(double overlap, Vec3 shear_increment, double kn, double ks,
                                    double mu, Vec3& fs, bool* sliding, double* trial2 = nullptr) {
  const double fn = kn * overlap;
  fs += ks * shear_increment;
  const double limit = mu * fn;
  const double f2 = Dot(fs, fs);
  if (trial2) *trial2 = f2;
  *sliding = false;
  if (f2 > limit * limit) {
    fs = (f2 > 0 ? limit / std::sqrt(f2) : 0.0) * fs;
    *sliding = true;
  }
  return fn;
}

}  // namespace demcal
