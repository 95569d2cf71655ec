// Rolling resistance, PFC's rrlinear: a rolling moment Mr with stiffness
// kr = ks R-bar^2 (R-bar = R1 R2 / (R1 + R2)) that resists relative bending
// rotation and slips at |Mr| = mu_r R-bar Fn. Models the rolling restraint of
// angular clay aggregates that spheres lack. Neutral mu_r = 0.
#pragma once
#include <cmath>

#include "../energy_ledger.h"
#include "../pair_kinematics.h"
#include "effect_definition.h"
#include "pair_effect.h"

namespace demcal {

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

struct RollingResistance : PairEffectHooks {
  struct Params {
    double friction = 0;  // mu_r [-]
  };
  static EffectDefinition Definition();
  static bool Active(const Params& p) { return p.friction > 0; }

  static constexpr bool kContactMoment = true;
  template <bool kEnergy>
  DEMCAL_LAW_INLINE static void ContactMoment(const Params& p, const PairGeometry& g,
                                              const PairMotion& mo, const PairBodies& b, double ks,
                                              double fn, double dt, Vec3& mr, Vec3& m,
                                              EnergyLedger* e) {
    const Vec3 wb = mo.wrel - Dot(mo.wrel, g.nrm) * g.nrm;
    const double rr = RollingRadius(b.ri, b.rj);
    const double kr = ks * rr * rr;
    mr = RotateIntoPlane(mr, g.nrm);
    double m2 = 0;
    const bool slipped =
        UpdateRollingMoment(mr, dt * wb, kr, p.friction * rr * fn, kEnergy ? &m2 : nullptr);
    if constexpr (kEnergy)
      if (slipped) e->rolling_slip += (m2 - Dot(mr, mr)) / (2 * kr);
    m += mr;
  }
  static double HistoryEnergy(const Params&, double ri, double rj, double ks, const Vec3& mr) {
    const double rr = RollingRadius(ri, rj);
    return 0.5 * Dot(mr, mr) / (ks * rr * rr);
  }
  static double TimestepBending(const Params&, double ri, double rj, double ks) {
    const double rr = RollingRadius(ri, rj);
    return ks * rr * rr;
  }
};

}  // namespace demcal
