// Parallel-bond beam stiffness and failure against the linearpbond formulas.
#include <catch2/catch.hpp>
#include <cmath>

#include "kernel/effects/bond_strength_scatter.h"
#include "kernel/effects/effect.h"
#include "kernel/parallel_bond.h"
#include "test_helpers.h"

using namespace demcal;
using namespace demcal::testing;

namespace {
constexpr double kR = 1e-3, kGap = 1e-9, kDt = 1e-6;

struct BondedPair {
  DemSystem sys;
  size_t i, j;
  double knb, ksb;
  BondGeometry g;
};

BondedPair MakeBondedPair(double bond_modulus, double tensile, double cohesion,
                          double bending_factor = 1.0) {
  MicroParameters m = Material(1e6, 0.5);
  m.bond_bending_factor = bending_factor;
  m.bond_effective_modulus = bond_modulus;
  m.bond_tensile_strength = tensile;
  m.bond_cohesion = cohesion;
  m.bond_stiffness_ratio = 2.0;
  DemSystem s = TwoSpheres(kR, kR, 2 * kR + kGap, SingleMaterialModel(m), false, kDt);
  REQUIRE(s.InstallBonds(0.01) == 1);
  const double knb = bond_modulus / (2 * kR);
  BondedPair b{std::move(s), 0, 0, knb, knb / 2.0, MakeBondGeometry(kR, kR, 1.0, bending_factor)};
  b.i = IndexOf(b.sys, 0);
  b.j = IndexOf(b.sys, 1);
  return b;
}
// Steps until the first bond break (1-based), or -1 within `limit` steps.
int StepsToBreak(DemSystem& sys, int limit) {
  for (int k = 1; k <= limit; ++k) {
    sys.Step();
    if (!sys.bond_breaks().empty()) return k;
  }
  return -1;
}
}  // namespace

TEST_CASE("bond geometry: R = lambda min R, A = pi R^2, I = pi R^4/4, J = 2I", "[bond]") {
  const BondGeometry g = MakeBondGeometry(2e-3, 1e-3, 0.5);
  CHECK(g.radius == Approx(0.5e-3));
  CHECK(g.area == Approx(M_PI * 0.25e-6));
  CHECK(g.inertia == Approx(M_PI * std::pow(0.5e-3, 4) / 4));
  CHECK(g.polar == Approx(2 * g.inertia));
  CHECK(BondNormalStiffness(2e-3, 1e-3, 3e6) == Approx(1e9));
}

TEST_CASE("bond in tension: F = kn_bar A delta", "[bond]") {
  BondedPair b = MakeBondedPair(1e6, 1e12, 1e12);
  const double v = 1e-3;
  b.sys.particles().vx[b.j] = v;
  for (int k = 0; k < 10; ++k) b.sys.Step();
  const double delta = 10 * v * kDt;
  CHECK(b.sys.particles().fx[b.j] == Approx(-b.knb * b.g.area * delta).epsilon(1e-9));
  CHECK(b.sys.particles().fx[b.i] == Approx(b.knb * b.g.area * delta).epsilon(1e-9));
}

TEST_CASE("bond in shear: F = ks_bar A delta_s", "[bond]") {
  BondedPair b = MakeBondedPair(1e6, 1e12, 1e12);
  const double v = 1e-3;
  b.sys.particles().vy[b.j] = v;
  for (int k = 0; k < 10; ++k) b.sys.Step();
  const double ds = 10 * v * kDt;
  CHECK(b.sys.particles().fy[b.j] == Approx(-b.ksb * b.g.area * ds).epsilon(1e-6));
}

TEST_CASE("bond in bending: M = kn_bar I theta, in twist: M = ks_bar J theta", "[bond]") {
  const double w = 0.5;
  {
    BondedPair b = MakeBondedPair(1e6, 1e12, 1e12);
    b.sys.particles().wz[b.i] = -w;  // counter-rotation: pure relative bending
    b.sys.particles().wz[b.j] = w;
    for (int k = 0; k < 10; ++k) b.sys.Step();
    const double theta = 2 * w * 10 * kDt;
    CHECK(b.sys.particles().tz[b.j] == Approx(-b.knb * b.g.inertia * theta).epsilon(1e-6));
    CHECK(b.sys.particles().tz[b.i] == Approx(b.knb * b.g.inertia * theta).epsilon(1e-6));
  }
  {
    BondedPair b = MakeBondedPair(1e6, 1e12, 1e12);
    b.sys.particles().wx[b.i] = -w;
    b.sys.particles().wx[b.j] = w;
    for (int k = 0; k < 10; ++k) b.sys.Step();
    const double theta = 2 * w * 10 * kDt;
    CHECK(b.sys.particles().tx[b.j] == Approx(-b.ksb * b.g.polar * theta).epsilon(1e-9));
  }
}

TEST_CASE("bond_bending_factor f: M = f kn_bar I theta, twist f ks_bar J theta, axial unchanged",
          "[bond]") {
  // A woven rib bends more easily than a solid rod of the same axial
  // stiffness: f scales I-bar and J-bar only.
  const double f = 0.1, w = 0.5, v = 1e-3;
  const BondGeometry solid = MakeBondGeometry(kR, kR, 1.0);
  const BondGeometry soft = MakeBondGeometry(kR, kR, 1.0, f);
  CHECK(soft.area == solid.area);
  CHECK(soft.inertia == Approx(f * solid.inertia).epsilon(1e-15));
  CHECK(soft.polar == Approx(f * solid.polar).epsilon(1e-15));
  CHECK(MakeBondGeometry(kR, kR, 1.0, 1.0).inertia == solid.inertia);  // exactly PFC's at 1
  const double theta = 2 * w * 10 * kDt;
  {
    BondedPair b = MakeBondedPair(1e6, 1e12, 1e12, f);
    b.sys.particles().wz[b.i] = -w;
    b.sys.particles().wz[b.j] = w;
    for (int k = 0; k < 10; ++k) b.sys.Step();
    CHECK(b.sys.particles().tz[b.j] == Approx(-f * b.knb * solid.inertia * theta).epsilon(1e-6));
  }
  {
    BondedPair b = MakeBondedPair(1e6, 1e12, 1e12, f);
    b.sys.particles().wx[b.i] = -w;
    b.sys.particles().wx[b.j] = w;
    for (int k = 0; k < 10; ++k) b.sys.Step();
    CHECK(b.sys.particles().tx[b.j] == Approx(-f * b.ksb * solid.polar * theta).epsilon(1e-9));
  }
  {
    BondedPair b = MakeBondedPair(1e6, 1e12, 1e12, f);
    b.sys.particles().vx[b.j] = v;
    for (int k = 0; k < 10; ++k) b.sys.Step();
    CHECK(b.sys.particles().fx[b.j] == Approx(-b.knb * solid.area * 10 * v * kDt).epsilon(1e-9));
  }
  // Out of (0, 1]: refused by name.
  MicroParameters m;
  std::string err;
  m.bond_bending_factor = 0;
  CHECK(!m.IsValid(&err));
  CHECK(err.find("bond_bending_factor") != std::string::npos);
  m.bond_bending_factor = 1.5;
  CHECK(!m.IsValid(&err));
}

TEST_CASE("bond breaks in tension at sigma_c and the pair reverts to linear", "[bond]") {
  const double e = 1e6, sc = 2e4;
  BondedPair b = MakeBondedPair(e, sc, 1e12);
  const double v = 1e-3;
  b.sys.particles().vx[b.j] = v;
  // Opening at failure: sigma_c / kn_bar.
  const double delta_f = sc / b.knb;
  const int expected = static_cast<int>(std::ceil(delta_f / (v * kDt)));
  const int broke_at = StepsToBreak(b.sys, 2 * expected);
  REQUIRE(broke_at > 0);
  CHECK(std::abs(broke_at - expected) <= 1);
  CHECK(b.sys.bond_breaks()[0].mode == BondFailure::kTensile);
  CHECK(b.sys.particles().fx[b.j] == 0.0);
  CHECK(b.sys.CountContacts().bonded == 0);
}

TEST_CASE("bond breaks in shear at c_bar - sigma tan(phi)", "[bond]") {
  // Small failure displacement, so the pair's rotation stays negligible.
  const double e = 1e6, c = 1e3;
  BondedPair b = MakeBondedPair(e, 1e12, c);
  const double v = 1e-3;
  b.sys.particles().vy[b.j] = v;
  const double ds_f = c / b.ksb;  // |Fs|/A = ks_bar ds
  const int expected = static_cast<int>(std::ceil(ds_f / (v * kDt)));
  const int broke_at = StepsToBreak(b.sys, 2 * expected);
  REQUIRE(broke_at > 0);
  CHECK(std::abs(broke_at - expected) <= 1);
  CHECK(b.sys.bond_breaks()[0].mode == BondFailure::kShear);
}

TEST_CASE("CheckBond uses the moment terms and the friction angle", "[bond]") {
  const BondGeometry g = MakeBondGeometry(1e-3, 1e-3, 1.0);
  BondStrength s{100.0, 100.0, std::tan(30 * M_PI / 180), 1.0};
  BondLoads l;
  l.mb = Vec3{0, 0, 60.0 * g.inertia / g.radius};  // bending stress 60 Pa
  l.fn = 30.0 * g.area;                            // tension 30 Pa
  CHECK(CheckBond(l, g, s) == BondFailure::kNone);
  l.fn = 41.0 * g.area;  // 101 Pa > 100
  CHECK(CheckBond(l, g, s) == BondFailure::kTensile);
  BondLoads t;
  t.fn = -100.0 * g.area;  // compression raises the shear strength to 100 + 57.7
  t.fs = Vec3{0, 150.0 * g.area, 0};
  CHECK(CheckBond(t, g, s) == BondFailure::kNone);
  t.fs = Vec3{0, 160.0 * g.area, 0};
  CHECK(CheckBond(t, g, s) == BondFailure::kShear);
}

TEST_CASE("bond_strength_scatter: Weibull factors with mean 1 and the predicted spread",
          "[bond][effects]") {
  for (double m : {2.0, 5.0}) {
    double sum = 0, sum2 = 0;
    const int n = 40000;
    for (int k = 0; k < n; ++k) {
      const double f = BondStrengthFactor(k, k + 1 + k % 7, m);
      CHECK(f > 0);
      sum += f;
      sum2 += f * f;
    }
    const double mean = sum / n, var = sum2 / n - mean * mean;
    const double g1 = std::tgamma(1 + 1 / m), g2 = std::tgamma(1 + 2 / m);
    CHECK(mean == Approx(1.0).epsilon(0.01));
    CHECK(std::sqrt(var) / mean == Approx(std::sqrt(g2 / (g1 * g1) - 1)).epsilon(0.03));
  }
  CHECK(BondStrengthFactor(3, 9, 4.0) == BondStrengthFactor(9, 3, 4.0));  // symmetric
  // The user's parameter (cv) maps to the modulus: cv = 1 is the exponential.
  CHECK(WeibullModulusForCv(1.0) == Approx(1.0).epsilon(1e-9));
  CHECK(WeibullModulusForCv(0.0) == 0.0);
  CHECK(WeibullModulusForCv(0.5227) == Approx(2.0).epsilon(1e-3));
}

TEST_CASE("bond_strength_scatter: a bond breaks in tension at its factor x sigma_c", "[bond]") {
  const double e = 1e6, sc = 2e4, m = 3.0;
  BondedPair b = MakeBondedPair(e, sc, 1e12);
  PhysicsModel model = b.sys.model();
  const double g1 = std::tgamma(1 + 1 / m), g2 = std::tgamma(1 + 2 / m);
  ApplyEffects(
      {{"bond_strength_scatter", {{"coefficient_of_variation", std::sqrt(g2 / (g1 * g1) - 1)}}}},
      model);
  CHECK(Coeffs<BondStrengthScatter>(
            model.pair[static_cast<int>(Group::kSoil)][static_cast<int>(Group::kSoil)])
            .weibull_modulus == Approx(m).epsilon(1e-9));
  b.sys.SetModel(model);
  const double f = BondStrengthFactor(0, 1, m);
  const double v = 1e-3;
  b.sys.particles().vx[b.j] = v;
  const int expected = static_cast<int>(std::ceil(f * sc / b.knb / (v * kDt)));
  const int broke_at = StepsToBreak(b.sys, 2 * expected + 10);
  REQUIRE(broke_at > 0);
  CHECK(std::abs(broke_at - expected) <= 1);
  CHECK(b.sys.bond_breaks()[0].mode == BondFailure::kTensile);
}
