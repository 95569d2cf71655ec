// The contact law's sub-models (kernel/contact_law.h) one at a time on two
// particles, against their closed forms: what the time step, the energy and
// the critical time step all use.
#include <catch2/catch.hpp>
#include <cmath>

#include "kernel/contact_law.h"

using namespace demcal;

namespace {

constexpr double kR = 1e-3, kMass = 1e-5;

PairParams Clay() { return PairParamsFrom(MicroParameters{}); }

// Two spheres of radius kR on the x axis, j at +x, `overlap` apart from
// touching (negative: a gap).
PairGeometry Along(double overlap) {
  const Vec3 d{2 * kR - overlap, 0, 0};
  return MakePairGeometry(d, Dot(d, d), kR, kR);
}

PairBodies Bodies() { return {kR, kR, kMass, kMass, 1, 2}; }

PairMotion Still(const PairGeometry& g) { return MakePairMotion(g, {}, {}, {}, {}); }

}  // namespace

TEST_CASE("contact law: the normal spring pushes the pair apart, Fn = kn overlap") {
  const PairParams pp = Clay();
  const PairGeometry g = Along(1e-5);
  ContactState st;
  uint8_t fl = 0;
  const PairStepResult r = StepPair<false>(pp, g, Still(g), Bodies(), 1e-6, false, st, fl);
  const double kn = M_PI * kR * kR * pp.modulus / (2 * kR);  // A E* / L
  CHECK(r.f.x == Approx(-kn * 1e-5));                        // on i, away from j
  CHECK(r.f.y == 0);
  CHECK(fl == kTouching);
  CHECK(PairStrainEnergy(pp, kR, kR, 1e-5, st, fl) == Approx(0.5 * kn * 1e-10));
  CHECK(PairAppliedForce(pp, g, Still(g), Bodies(), false, st, fl).normal == Approx(kn * 1e-5));
  // Apart: no force, and the touching state is cleared.
  const PairGeometry apart = Along(-1e-5);
  const PairStepResult a = StepPair<false>(pp, apart, Still(apart), Bodies(), 1e-6, false, st, fl);
  CHECK(a.f.x == 0);
  CHECK(fl == 0);
  CHECK_FALSE(PairInteracts(pp, false, fl,
                            Dot(Vec3{2 * kR + 1e-5, 0, 0}, Vec3{2 * kR + 1e-5, 0, 0}), kR, kR));
}

TEST_CASE("contact law: shear grows by ks ds and slips at mu Fn") {
  PairParams pp = Clay();
  const PairGeometry g = Along(1e-5);
  const double kn = LinearNormalStiffness(kR, kR, pp.modulus), ks = kn * pp.inv_stiffness_ratio;
  ContactState st;
  uint8_t fl = 0;
  // j slides along +y at 1 mm/s for one step of 1 us: ds = 1e-9 m.
  const PairMotion mo = MakePairMotion(g, {}, {}, {0, 1e-3, 0}, {});
  PairStepResult r = StepPair<false>(pp, g, mo, Bodies(), 1e-6, false, st, fl);
  CHECK(r.f.y == Approx(ks * 1e-9));  // i is dragged along with j
  CHECK_FALSE(fl & kSliding);
  // A long slide reaches the Coulomb limit.
  const PairMotion fast = MakePairMotion(g, {}, {}, {0, 10.0, 0}, {});
  r = StepPair<false>(pp, g, fast, Bodies(), 1e-6, false, st, fl);
  CHECK(r.f.y == Approx(pp.friction * kn * 1e-5));
  CHECK(fl & kSliding);
}

TEST_CASE("contact law: rolling resistance resists relative spin up to mu_r R Fn") {
  PairParams pp = Clay();
  Coeffs<RollingResistance>(pp).friction = 0.2;
  const PairGeometry g = Along(1e-5);
  const double kn = LinearNormalStiffness(kR, kR, pp.modulus), ks = kn * pp.inv_stiffness_ratio;
  const double rr = kR / 2;  // R1 R2 / (R1 + R2)
  ContactState st;
  uint8_t fl = 0;
  // j spins about z relative to i: a bending rotation of 1e-6 rad in the step.
  const PairMotion mo = MakePairMotion(g, {}, {}, {}, {0, 0, 1.0});
  const PairStepResult r = StepPair<true>(pp, g, mo, Bodies(), 1e-6, false, st, fl);
  CHECK(r.m.z == Approx(ks * rr * rr * 1e-6));
  // Off when the template flag is off (the default path).
  ContactState st2;
  uint8_t fl2 = 0;
  CHECK(StepPair<false>(pp, g, mo, Bodies(), 1e-6, false, st2, fl2).m.z == 0);
  // Capped.
  const PairMotion spin = MakePairMotion(g, {}, {}, {}, {0, 0, 1e4});
  const PairStepResult c = StepPair<true>(pp, g, spin, Bodies(), 1e-6, false, st, fl);
  CHECK(c.m.z == Approx(0.2 * rr * kn * 1e-5));
  // The critical time step's rotational stiffness: the rolling spring, and
  // the bond's bending and twisting where bonds can form.
  const BondStiffness b = BondStiffnessOf(pp, kR, kR);
  CHECK(PairStiffnessForTimestep(pp, kR, kR, false).bending ==
        Approx(ks * rr * rr + b.kn * b.g.inertia + b.ks * b.g.polar));
  pp.bond_modulus = 0;
  CHECK(PairStiffnessForTimestep(pp, kR, kR, false).bending == Approx(ks * rr * rr));
}

TEST_CASE("contact law: the viscous dashpot adds 2 beta sqrt(m* kn) vn") {
  PairParams pp = Clay();
  Coeffs<ViscousDamping>(pp).critical_ratio = 0.3;
  const PairGeometry g = Along(1e-5);
  const double kn = LinearNormalStiffness(kR, kR, pp.modulus);
  ContactState st;
  uint8_t fl = 0;
  const PairMotion approach = MakePairMotion(g, {}, {}, {-0.01, 0, 0}, {});  // j towards i
  const PairStepResult r = StepPair<false>(pp, g, approach, Bodies(), 1e-6, false, st, fl);
  const double c = 2 * 0.3 * std::sqrt(0.5 * kMass * kn);
  CHECK(r.f.x == Approx(-kn * 1e-5 - c * 0.01));  // both push i away from j
  // The force the equilibrium check and the snapshots read is the one applied.
  CHECK(PairAppliedForce(pp, g, approach, Bodies(), false, st, fl).normal ==
        Approx(kn * 1e-5 + c * 0.01));
}

TEST_CASE("contact law: suction pulls across a small gap, s pi r^2, and not beyond it") {
  PairParams pp = Clay();
  Coeffs<SuctionCohesion>(pp).suction = 2e4;
  const PairGeometry near = Along(-0.02 * kR);  // gap 2% of r < 5%
  ContactState st;
  uint8_t fl = 0;
  CHECK(PairInteracts(pp, true, fl, near.dist * near.dist, kR, kR));
  const PairStepResult r = StepPair<false>(pp, near, Still(near), Bodies(), 1e-6, true, st, fl);
  CHECK(r.f.x == Approx(2e4 * M_PI * kR * kR));  // i pulled towards j (+x)
  CHECK(PairAppliedForce(pp, near, Still(near), Bodies(), true, st, fl).normal ==
        Approx(-2e4 * M_PI * kR * kR));  // tension
  const PairGeometry far = Along(-0.1 * kR);
  CHECK_FALSE(PairInteracts(pp, true, fl, far.dist * far.dist, kR, kR));
}

TEST_CASE("contact law: a bond carries tension kn-bar A dn and breaks at its strength") {
  PairParams pp = Clay();
  const PairGeometry g = Along(0);
  const BondStiffness b = BondStiffnessOf(pp, kR, kR);
  ContactState st;
  uint8_t fl = kBonded;
  // j moves away by 1e-9 m in the step.
  const PairMotion open = MakePairMotion(g, {}, {}, {1e-3, 0, 0}, {});
  PairStepResult r = StepPair<false>(pp, g, open, Bodies(), 1e-6, false, st, fl);
  CHECK(r.failure == BondFailure::kNone);
  CHECK(r.f.x == Approx(b.kn * b.g.area * 1e-9));  // i pulled towards j
  CHECK(PairStrainEnergy(pp, kR, kR, 0, st, fl) ==
        Approx(0.5 * st.bond.fn * st.bond.fn / (b.kn * b.g.area)));
  // Opened until sigma = Fn / A passes sigma-bar_c: a tensile failure.
  const double dn_fail = 1.01 * pp.strength.tensile / b.kn;
  const PairMotion far = MakePairMotion(g, {}, {}, {dn_fail / 1e-6, 0, 0}, {});
  r = StepPair<false>(pp, g, far, Bodies(), 1e-6, false, st, fl);
  CHECK(r.failure == BondFailure::kTensile);
  CHECK_FALSE(fl & kBonded);
  CHECK(r.f.x == 0);
}

TEST_CASE("contact law: bond strength scatter draws a factor per pair, mean one") {
  PairParams pp = Clay();
  BondStrengthScatter::Params& w = Coeffs<BondStrengthScatter>(pp);
  w.weibull_modulus = WeibullModulusForCv(0.3);
  w.inv_modulus = 1 / w.weibull_modulus;
  w.gamma = std::tgamma(1 + w.inv_modulus);
  double sum = 0, sum2 = 0;
  const int n = 20000;
  for (int k = 0; k < n; ++k) {
    const double f =
        BondStrengthOf(pp, {kR, kR, kMass, kMass, 7u, static_cast<uint32_t>(k + 8)}).tensile /
        pp.strength.tensile;
    sum += f;
    sum2 += f * f;
  }
  const double mean = sum / n, cv = std::sqrt(sum2 / n - mean * mean) / mean;
  CHECK(mean == Approx(1).epsilon(0.01));
  CHECK(cv == Approx(0.3).epsilon(0.05));
  // The same pair draws the same factor, in either order.
  CHECK(BondStrengthOf(pp, {kR, kR, kMass, kMass, 3, 9}).tensile ==
        BondStrengthOf(pp, {kR, kR, kMass, kMass, 9, 3}).tensile);
}

TEST_CASE("contact law: a wall stores 1/2 kw overlap^2 with kw = pi R E*") {
  CHECK(WallStrainEnergy(kR, 1e6, 1e-5) == Approx(0.5 * M_PI * kR * 1e6 * 1e-10));
  CHECK(WallStrainEnergy(kR, 1e6, -1e-5) == 0);
}
