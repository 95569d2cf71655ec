// The contact law, written once. A pair of particles (and a particle
// against a rigid wall: the same sub-models with one side that does not
// move) interacts through sub-models, each with its coefficients in
// PairParams and its history in ContactState:
//   normal      linear, no tension: Fn = kn overlap, kn = A E*/L (linear_contact.h)
//   tangential  incremental, Coulomb slip: Fs += ks ds, |Fs| <= mu Fn
//   rolling     effect rolling_resistance: Mr += kr dtheta_b, |Mr| <= mu_r R Fn
//   damping     effect viscous_damping: a normal dashpot
//   suction     effect suction_cohesion: a meniscus force across small gaps
//   bond        the parallel bond (parallel_bond.h), its strength scattered
//               by effect bond_strength_scatter
// Everything that evaluates a pair goes through these functions: the time
// step (StepPair), the critical time step (PairStiffnessForTimestep), the
// equilibrium check and snapshots (PairAppliedForce) and the stored energy
// (PairStrainEnergy); walls use WallNormalStiffness, the tangential
// sub-model and WallStrainEnergy.
#pragma once
#include <algorithm>
#include <cmath>
#include <cstdint>

#include "contact_state.h"
#include "effects/bond_strength_scatter.h"
#include "effects/rolling_resistance.h"
#include "effects/suction_cohesion.h"
#include "effects/viscous_damping.h"
#include "energy_ledger.h"
#include "linear_contact.h"
#include "parallel_bond.h"
#include "physics_model.h"
#include "vec3.h"

namespace demcal {

// The time step's path through the law is inlined into the pair loop (GCC
// otherwise keeps StepPair out of line: a call and its arguments through
// memory for every pair at every step).
#define DEMCAL_LAW_INLINE [[gnu::always_inline]] inline

// Whether a pair is in play this step: bonded, overlapping, or (suction on
// for this pair) within the meniscus' reach. d2: squared centre distance.
DEMCAL_LAW_INLINE bool PairInteracts(const PairParams& pp, bool suction_on, uint8_t flags,
                                     double d2, double ri, double rj) {
  const double rsum = ri + rj;
  if ((flags & kBonded) || d2 < rsum * rsum) return true;
  const double reach = rsum + kSuctionGapRatio * std::min(ri, rj);
  return suction_on && pp.suction > 0 && d2 < reach * reach;
}

// The pair's geometry: d = x_j - x_i, its length, the normal from i to j,
// the overlap, and the arms from each centre to the contact point (the
// middle of the overlap, or of the gap).
struct PairGeometry {
  double dist = 0, overlap = 0;
  Vec3 nrm, arm_i, arm_j;
};
DEMCAL_LAW_INLINE PairGeometry MakePairGeometry(const Vec3& d, double d2, double ri, double rj) {
  PairGeometry g;
  g.dist = std::sqrt(d2);
  g.nrm = (1.0 / g.dist) * d;
  g.overlap = (ri + rj) - g.dist;
  g.arm_i = (ri - 0.5 * g.overlap) * g.nrm;
  g.arm_j = g.arm_i - d;
  return g;
}

// What the pair's bodies do at the contact point: j's velocity relative to
// i's, its normal and tangential parts, and j's spin relative to i's.
struct PairMotion {
  Vec3 vrel, vt, wrel;
  double vn = 0;
};
DEMCAL_LAW_INLINE PairMotion MakePairMotion(const PairGeometry& g, const Vec3& vi, const Vec3& wi,
                                            const Vec3& vj, const Vec3& wj) {
  PairMotion m;
  m.vrel = (vj + Cross(wj, g.arm_j)) - (vi + Cross(wi, g.arm_i));
  m.vn = Dot(m.vrel, g.nrm);
  m.vt = m.vrel - m.vn * g.nrm;
  m.wrel = wj - wi;
  return m;
}

// The bodies a pair joins: radii, masses (the dashpot's) and tags (the bond
// strength scatter's per-pair draw).
struct PairBodies {
  double ri = 0, rj = 0, mi = 0, mj = 0;
  uint32_t tag_i = 0, tag_j = 0;
};

// The bond's section and stiffnesses per unit area of a pair.
struct BondStiffness {
  BondGeometry g;
  double kn = 0, ks = 0;  // kn-bar, ks-bar [Pa/m]
};
DEMCAL_LAW_INLINE BondStiffness BondStiffnessOf(const PairParams& pp, double ri, double rj) {
  BondStiffness b;
  b.g = MakeBondGeometry(ri, rj, pp.bond_radius_multiplier, pp.bond_bending_factor);
  b.kn = BondNormalStiffness(ri, rj, pp.bond_modulus);
  b.ks = b.kn * pp.bond_inv_stiffness_ratio;
  return b;
}

// The bond's strength for this pair (scattered per pair when the effect is on).
DEMCAL_LAW_INLINE BondStrength BondStrengthOf(const PairParams& pp, const PairBodies& b) {
  if (!(pp.bond_weibull_modulus > 0)) return pp.strength;
  BondStrength s = pp.strength;
  const double f =
      BondStrengthFactor(b.tag_i, b.tag_j, pp.bond_weibull_inv_modulus, pp.bond_weibull_gamma);
  s.tensile *= f;
  s.cohesion *= f;
  return s;
}

// The energy the contact's history springs hold: shear (ks) and rolling
// (kr = ks R-bar^2); kn is the pair's normal stiffness.
inline double ContactSpringEnergy(const PairParams& pp, double ri, double rj, double kn,
                                  const ContactState& st) {
  const double ks = kn * pp.inv_stiffness_ratio;
  double e = 0.5 * Dot(st.fs, st.fs) / ks;
  if (pp.rolling_friction > 0) {
    const double rr = RollingRadius(ri, rj);
    e += 0.5 * Dot(st.mr, st.mr) / (ks * rr * rr);
  }
  return e;
}

// The energy a bond's four springs hold under loads `bl`.
inline double BondStrainEnergy(const BondLoads& bl, const BondStiffness& b) {
  return 0.5 * bl.fn * bl.fn / (b.kn * b.g.area) + 0.5 * Dot(bl.fs, bl.fs) / (b.ks * b.g.area) +
         0.5 * bl.mt * bl.mt / (b.ks * b.g.polar) + 0.5 * Dot(bl.mb, bl.mb) / (b.kn * b.g.inertia);
}

// One step of the law over dt: updates the pair's history (`st`, `flags`:
// touching, sliding, bonded) and returns the force and the moment beyond
// arm x force on i (j gets -f and its own arm's moment minus m). A bond
// that fails this step is cleared and its failure mode returned. With
// kEnergy, what the step dissipates is added to *e (energy_ledger.h).
struct PairStepResult {
  Vec3 f, m;
  BondFailure failure = BondFailure::kNone;
};
template <bool kRolling, bool kEnergy = false>
DEMCAL_LAW_INLINE PairStepResult StepPair(const PairParams& pp, const PairGeometry& g,
                                          const PairMotion& mo, const PairBodies& b, double dt,
                                          bool suction_on, ContactState& st, uint8_t& fl,
                                          EnergyLedger* e = nullptr) {
  PairStepResult out;
  Vec3& f = out.f;
  Vec3& m = out.m;
  if (g.overlap > 0) {
    if (!(fl & kTouching)) {
      st.fs = Vec3{};
      st.mr = Vec3{};
      fl |= kTouching;
    }
    const double kn = LinearNormalStiffness(b.ri, b.rj, pp.modulus);
    const double ks = kn * pp.inv_stiffness_ratio;
    st.fs = RotateIntoPlane(st.fs, g.nrm);
    bool sliding;
    double trial2 = 0;
    const double fn = EvaluateLinearContact(g.overlap, dt * mo.vt, kn, ks, pp.friction, st.fs,
                                            &sliding, kEnergy ? &trial2 : nullptr);
    if constexpr (kEnergy)
      if (sliding) e->contact_slip += (trial2 - Dot(st.fs, st.fs)) / (2 * ks);
    fl = sliding ? (fl | kSliding) : (fl & ~kSliding);
    f = st.fs - fn * g.nrm;
    if (pp.viscous_ratio > 0) {  // effect viscous_damping (vn < 0 approaching)
      const double c = ViscousDashpot(pp.viscous_ratio, b.mi, b.mj, kn);
      f += c * mo.vn * g.nrm;
      if constexpr (kEnergy) e->dashpot += c * mo.vn * mo.vn * dt;
    }
    if constexpr (kRolling) {
      if (pp.rolling_friction > 0) {
        const Vec3 wb = mo.wrel - Dot(mo.wrel, g.nrm) * g.nrm;
        const double rr = RollingRadius(b.ri, b.rj);
        const double kr = ks * rr * rr;
        st.mr = RotateIntoPlane(st.mr, g.nrm);
        double m2 = 0;
        const bool slipped = UpdateRollingMoment(st.mr, dt * wb, kr, pp.rolling_friction * rr * fn,
                                                 kEnergy ? &m2 : nullptr);
        if constexpr (kEnergy)
          if (slipped) e->rolling_slip += (m2 - Dot(st.mr, st.mr)) / (2 * kr);
        m += st.mr;
      }
    }
  } else if (fl & kTouching) {
    if constexpr (kEnergy)
      e->history_dropped +=
          ContactSpringEnergy(pp, b.ri, b.rj, LinearNormalStiffness(b.ri, b.rj, pp.modulus), st);
    st.fs = Vec3{};
    st.mr = Vec3{};
    fl &= ~(kTouching | kSliding);
  }
  if (fl & kBonded) {
    const BondStiffness bs = BondStiffnessOf(pp, b.ri, b.rj);
    const double wn = Dot(mo.wrel, g.nrm);
    BondLoads& bl = st.bond;
    bl.fs = RotateIntoPlane(bl.fs, g.nrm);
    bl.mb = RotateIntoPlane(bl.mb, g.nrm);
    IncrementBond(bl, bs.g, bs.kn, bs.ks, dt * mo.vn, dt * mo.vt, dt * wn,
                  dt * (mo.wrel - wn * g.nrm));
    out.failure = CheckBond(bl, bs.g, BondStrengthOf(pp, b));
    if (out.failure != BondFailure::kNone) {
      if constexpr (kEnergy) e->bond_breakage += BondStrainEnergy(bl, bs);
      fl &= ~kBonded;
      bl = BondLoads{};
    } else {
      f += bl.fn * g.nrm + bl.fs;
      m += bl.mt * g.nrm + bl.mb;
    }
  }
  if (suction_on && pp.suction > 0)  // attraction along the normal, towards j
    f += SuctionForce(pp.suction, b.ri, b.rj, -g.overlap) * g.nrm;
  return out;
}

// The stiffness a pair adds to each of its particles for the critical time
// step: translation (normal and shear), and rotation excluding the R^2 arm
// factor of the shear (rolling and bond bending/twisting).
struct TimestepStiffness {
  double normal = 0, shear = 0, bending = 0;
};
inline TimestepStiffness PairStiffnessForTimestep(const PairParams& pp, double ri, double rj,
                                                  bool bonded) {
  TimestepStiffness k;
  const double kn = LinearNormalStiffness(ri, rj, pp.modulus);
  const double ks = kn * pp.inv_stiffness_ratio;
  k.normal = kn;
  k.shear = ks;
  k.bending = 0;
  if (pp.rolling_friction > 0) {
    const double rr = RollingRadius(ri, rj);
    k.bending += ks * rr * rr;
  }
  if (bonded || pp.bond_modulus > 0) {
    const BondStiffness b = BondStiffnessOf(pp, ri, rj);
    k.normal += b.kn * b.g.area;
    k.shear += b.ks * b.g.area;
    k.bending += b.kn * b.g.inertia + b.ks * b.g.polar;
  }
  return k;
}

// The force the pair applies at its current state (what StepPair applies,
// without updating the history): the normal force, compression positive,
// with the dashpot, the bond's tension and the suction in it, and the
// magnitude of the shear (contact and bond). The equilibrium check's scale
// and the contact forces of snapshots.
struct PairForceMagnitudes {
  double normal = 0, shear = 0;  // [N]
};
inline PairForceMagnitudes PairAppliedForce(const PairParams& pp, const PairGeometry& g,
                                            const PairMotion& mo, const PairBodies& b,
                                            bool suction_on, const ContactState& st, uint8_t fl) {
  PairForceMagnitudes f;
  if ((fl & kTouching) && g.overlap > 0) {
    const double kn = LinearNormalStiffness(b.ri, b.rj, pp.modulus);
    f.normal = kn * g.overlap;
    if (pp.viscous_ratio > 0) f.normal -= ViscousDashpot(pp.viscous_ratio, b.mi, b.mj, kn) * mo.vn;
  }
  Vec3 shear = st.fs;
  if (fl & kBonded) {
    f.normal -= st.bond.fn;  // bond tension counts against compression
    shear += st.bond.fs;
  }
  if (suction_on && pp.suction > 0) f.normal -= SuctionForce(pp.suction, b.ri, b.rj, -g.overlap);
  f.shear = Norm(shear);
  return f;
}

// The elastic energy the pair stores: the contact's normal, shear and
// rolling springs and the bond's four (the dashpot stores none; the
// suction's potential is PairSuctionEnergy).
inline double PairStrainEnergy(const PairParams& pp, double ri, double rj, double overlap,
                               const ContactState& st, uint8_t fl) {
  double e = 0;
  const double kn = LinearNormalStiffness(ri, rj, pp.modulus);
  if (overlap > 0) {
    e += 0.5 * kn * overlap * overlap;
    if (fl & kTouching) e += ContactSpringEnergy(pp, ri, rj, kn, st);
  }
  if (fl & kBonded) e += BondStrainEnergy(st.bond, BondStiffnessOf(pp, ri, rj));
  return e;
}

// The suction's potential for the pair (0 without the effect).
inline double PairSuctionEnergy(const PairParams& pp, bool suction_on, double ri, double rj,
                                double overlap) {
  return suction_on && pp.suction > 0 ? SuctionPotential(pp.suction, ri, rj, -overlap) : 0.0;
}

// A particle of radius r against a rigid wall of modulus E* (normal only:
// the platens' friction is the tangential sub-model on the wall's side).
inline double WallStrainEnergy(double r, double modulus, double overlap) {
  return overlap > 0 ? 0.5 * WallNormalStiffness(r, modulus) * overlap * overlap : 0.0;
}

}  // namespace demcal
