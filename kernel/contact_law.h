// The contact law, written once. A pair of particles (and a particle
// against a rigid wall: the same sub-models with one side that does not
// move) interacts through sub-models, each with its coefficients in
// PairParams and its history in ContactState:
//   normal      linear, no tension: Fn = kn overlap, kn = A E*/L (linear_contact.h)
//   tangential  incremental, Coulomb slip: Fs += ks ds, |Fs| <= mu Fn
//   bond        the parallel bond (parallel_bond.h)
// and the pair effects' hooks (effects/pair_effect.h), called where each
// acts: a force along the normal of a touching pair (viscous_damping's
// dashpot), a moment with its history (rolling_resistance), the bond's
// strength (bond_strength_scatter), an attraction across small gaps
// (suction_cohesion, grid_interface_suction). The law names no effect.
// Everything that evaluates a pair goes through these functions: the time
// step (StepPair), the critical time step (PairStiffnessForTimestep), the
// equilibrium check and snapshots (PairAppliedForce) and the stored energy
// (PairStrainEnergy); walls use WallNormalStiffness, the tangential
// sub-model and WallStrainEnergy. The one exception, for speed: the time
// step's default path is repeated over four pairs at once in pair_lanes_impl.h,
// operation for operation; a change here must be made there too, and the
// test "the pair lanes give the scalar law's bits" fails until it is.
#pragma once
#include <algorithm>
#include <cmath>
#include <cstdint>

#include "contact_state.h"
#include "effects/effect_list.h"
#include "energy_ledger.h"
#include "linear_contact.h"
#include "pair_kinematics.h"
#include "parallel_bond.h"
#include "physics_model.h"
#include "vec3.h"

namespace demcal {

// Whether a pair is in play this step: bonded, overlapping, or within the
// reach of an effect acting on it (far_on: PhysicsModel::ActsAtDistance()).
// d2: squared centre distance.
DEMCAL_LAW_INLINE bool PairInteracts(const PairParams& pp, bool far_on, uint8_t flags, double d2,
                                     double ri, double rj) {
  const double rsum = ri + rj;
  if ((flags & kBonded) || d2 < rsum * rsum) return true;
  if (!far_on) return false;
  bool in_reach = false;
  ForEachPairEffect([&](auto e) {
    using E = decltype(e);
    if constexpr (E::kReach) {
      const auto& p = Coeffs<E>(pp);
      if (E::Active(p)) {
        const double reach = rsum + E::Reach(p, ri, rj);
        in_reach = in_reach || d2 < reach * reach;
      }
    }
  });
  return in_reach;
}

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

// The bond's strength for this pair (as the effects scale it).
DEMCAL_LAW_INLINE BondStrength BondStrengthOf(const PairParams& pp, const PairBodies& b) {
  BondStrength s = pp.strength;
  ForEachPairEffect([&](auto e) {
    using E = decltype(e);
    if constexpr (E::kBondStrength)
      if (E::Active(Coeffs<E>(pp))) E::ScaleBondStrength(Coeffs<E>(pp), b, s);
  });
  return s;
}

// The energy the contact's history springs hold: shear and the effects'
// moment springs; kn is the pair's normal stiffness.
inline double ContactSpringEnergy(const PairParams& pp, double ri, double rj, double kn,
                                  const ContactState& st) {
  const double ks = kn * pp.inv_stiffness_ratio;
  double e = 0.5 * Dot(st.fs, st.fs) / ks;
  ForEachPairEffect([&](auto eff) {
    using E = decltype(eff);
    if constexpr (E::kContactMoment)
      if (E::Active(Coeffs<E>(pp))) e += E::HistoryEnergy(Coeffs<E>(pp), ri, rj, ks, st.mr);
  });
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
template <bool kMoments, bool kEnergy = false>
DEMCAL_LAW_INLINE PairStepResult StepPair(const PairParams& pp, const PairGeometry& g,
                                          const PairMotion& mo, const PairBodies& b, double dt,
                                          bool far_on, ContactState& st, uint8_t& fl,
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
    ForEachPairEffect([&](auto eff) {
      using E = decltype(eff);
      if constexpr (E::kContactTension)
        if (E::Active(Coeffs<E>(pp)))
          f += E::template ContactTension<kEnergy>(Coeffs<E>(pp), mo, b, kn, dt, e) * g.nrm;
      if constexpr (kMoments && E::kContactMoment)
        if (E::Active(Coeffs<E>(pp)))
          E::template ContactMoment<kEnergy>(Coeffs<E>(pp), g, mo, b, ks, fn, dt, st.mr, m, e);
    });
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
  if (far_on)  // attraction along the normal, towards j
    ForEachPairEffect([&](auto eff) {
      using E = decltype(eff);
      if constexpr (E::kReach)
        if (E::Active(Coeffs<E>(pp))) f += E::PairTension(Coeffs<E>(pp), b, g.overlap) * g.nrm;
    });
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
  ForEachPairEffect([&](auto e) {
    using E = decltype(e);
    if constexpr (E::kContactMoment)
      if (E::Active(Coeffs<E>(pp))) k.bending += E::TimestepBending(Coeffs<E>(pp), ri, rj, ks);
  });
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
                                            const PairMotion& mo, const PairBodies& b, bool far_on,
                                            const ContactState& st, uint8_t fl) {
  PairForceMagnitudes f;
  if ((fl & kTouching) && g.overlap > 0) {
    const double kn = LinearNormalStiffness(b.ri, b.rj, pp.modulus);
    f.normal = kn * g.overlap;
    ForEachPairEffect([&](auto e) {
      using E = decltype(e);
      if constexpr (E::kContactTension)
        if (E::Active(Coeffs<E>(pp)))
          f.normal -= E::template ContactTension<false>(Coeffs<E>(pp), mo, b, kn, 0.0, nullptr);
    });
  }
  Vec3 shear = st.fs;
  if (fl & kBonded) {
    f.normal -= st.bond.fn;  // bond tension counts against compression
    shear += st.bond.fs;
  }
  if (far_on)
    ForEachPairEffect([&](auto e) {
      using E = decltype(e);
      if constexpr (E::kReach)
        if (E::Active(Coeffs<E>(pp))) f.normal -= E::PairTension(Coeffs<E>(pp), b, g.overlap);
    });
  f.shear = Norm(shear);
  return f;
}

// The elastic energy the pair stores: the contact's normal, shear and
// rolling springs and the bond's four (the dashpot stores none; the
// suction's potential is PairGapPotential).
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

// The potential of the effects acting across gaps (suction), 0 without them.
inline double PairGapPotential(const PairParams& pp, bool far_on, double ri, double rj,
                               double overlap) {
  double u = 0;
  if (far_on)
    ForEachPairEffect([&](auto e) {
      using E = decltype(e);
      if constexpr (E::kReach)
        if (E::Active(Coeffs<E>(pp))) u += E::PairPotential(Coeffs<E>(pp), ri, rj, overlap);
    });
  return u;
}

// A particle of radius r against a rigid wall of modulus E* (normal only:
// the platens' friction is the tangential sub-model on the wall's side).
inline double WallStrainEnergy(double r, double modulus, double overlap) {
  return overlap > 0 ? 0.5 * WallNormalStiffness(r, modulus) * overlap * overlap : 0.0;
}

}  // namespace demcal
