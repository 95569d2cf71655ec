// Parallel bond as in PFC's linearpbond: an elastic beam of radius
// R-bar = lambda-bar min(R1,R2) between two particles that carries tension,
// shear, twisting and bending incrementally, and fails in tension or shear.
#pragma once
#include <algorithm>
#include <cmath>

#include "vec3.h"

namespace demcal {

struct BondGeometry {
  double radius = 0;   // R-bar [m]
  double area = 0;     // A-bar = pi R-bar^2
  double inertia = 0;  // I-bar = pi R-bar^4 / 4
  double polar = 0;    // J-bar = 2 I-bar
};

// bending_factor scales I-bar and J-bar (not A-bar): 1 is PFC's solid
// section; below 1 a bond that bends and twists more easily than it
// stretches (a woven rib, not a rod). At 1 the values are exactly PFC's.
inline BondGeometry MakeBondGeometry(double ri, double rj, double lambda,
                                     double bending_factor = 1.0) {
  BondGeometry g;
  g.radius = lambda * std::min(ri, rj);
  g.area = M_PI * g.radius * g.radius;
  g.inertia = 0.25 * M_PI * g.radius * g.radius * g.radius * g.radius * bending_factor;
  g.polar = 2.0 * g.inertia;
  return g;
}

// Bond stiffness per unit area: kn-bar = E-bar*/L with L = R1 + R2.
// Through 1/L, as LinearNormalStiffness.
inline double BondNormalStiffness(double ri, double rj, double bond_modulus) {
  return bond_modulus * (1.0 / (ri + rj));
}

// Loads carried by the bond, acting on the first particle of the pair.
struct BondLoads {
  double fn = 0;  // normal force, tension positive [N]
  Vec3 fs;        // shear force [N]
  double mt = 0;  // twisting moment about the normal [N m]
  Vec3 mb;        // bending moment [N m]
};

// Increments from the relative motion of the second particle with respect to
// the first over one step: normal opening dn, shear displacement ds, twist
// angle dtwist and bending rotation dbend.
inline void IncrementBond(BondLoads& b, const BondGeometry& g, double kn_bar, double ks_bar,
                          double dn, Vec3 ds, double dtwist, Vec3 dbend) {
  b.fn += kn_bar * g.area * dn;
  b.fs += (ks_bar * g.area) * ds;
  b.mt += ks_bar * g.polar * dtwist;
  b.mb += (kn_bar * g.inertia) * dbend;
}

enum class BondFailure : unsigned char { kNone = 0, kTensile = 1, kShear = 2 };

struct BondStrength {
  double tensile = 0;       // sigma-bar_c [Pa]
  double cohesion = 0;      // c-bar [Pa]
  double tan_friction = 0;  // tan(phi-bar)
  double beta = 1;          // moment contribution
};

// sigma_max = Fn/A + beta |Mb| R/I against sigma_c (tension only);
// tau_max = |Fs|/A + beta |Mt| R/J against c - sigma tan(phi).
// This runs for every bond at every step, so both tests are multiplied
// through by A, I and J and compared in squares: no division, no root.
inline BondFailure CheckBond(const BondLoads& b, const BondGeometry& g, const BondStrength& s) {
  // Tension: (sigma_c - Fn/A) A = sigma_c A - Fn = t; fails when t <= 0 or
  // beta |Mb| R / I >= t / A, i.e. (beta R A)^2 |Mb|^2 >= (t I)^2.
  const double t = s.tensile * g.area - b.fn;
  const double kt = s.beta * g.radius * g.area;
  const double ti = t * g.inertia;
  if (t <= 0 || kt * kt * Dot(b.mb, b.mb) >= ti * ti) return BondFailure::kTensile;
  // Shear: (c - (Fn/A) tan(phi) - beta |Mt| R / J) A J = u; fails when u <= 0
  // or |Fs| / A >= u / (A J), i.e. |Fs|^2 J^2 >= u^2.
  const double u = (s.cohesion * g.area - b.fn * s.tan_friction) * g.polar -
                   s.beta * std::fabs(b.mt) * g.radius * g.area;
  if (u <= 0 || Dot(b.fs, b.fs) * g.polar * g.polar >= u * u) return BondFailure::kShear;
  return BondFailure::kNone;
}

}  // namespace demcal
