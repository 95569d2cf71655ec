// The linear contact law against its analytic forms.
#include <catch2/catch.hpp>

#include "kernel/effects/effect.h"
#include "kernel/effects/rolling_resistance.h"
#include "kernel/linear_contact.h"
#include "test_helpers.h"

using namespace demcal;
using namespace demcal::testing;

TEST_CASE("normal force is kn * overlap with kn = pi min(R)^2 E*/(R1+R2)", "[contact]") {
  const double r1 = 1e-3, r2 = 0.5e-3, e = 2e6, overlap = 1e-6;
  PhysicsModel model = SingleMaterialModel(Material(e));
  DemSystem s = TwoSpheres(r1, r2, r1 + r2 - overlap, model);
  s.Step();
  const double kn = M_PI * r2 * r2 * e / (r1 + r2);
  const size_t i = IndexOf(s, 0), j = IndexOf(s, 1);
  CHECK(s.particles().fx[i] == Approx(-kn * overlap).epsilon(1e-9));
  CHECK(s.particles().fx[j] == Approx(kn * overlap).epsilon(1e-9));
  CHECK(LinearNormalStiffness(r1, r2, e) == Approx(kn));
  CHECK(WallNormalStiffness(r1, e) == Approx(M_PI * r1 * e));
}

TEST_CASE("no tension: separated spheres feel no force", "[contact]") {
  PhysicsModel model = SingleMaterialModel(Material());
  DemSystem s = TwoSpheres(1e-3, 1e-3, 2e-3 + 1e-7, model);
  s.Step();
  CHECK(s.particles().fx[0] == 0.0);
  CHECK(s.particles().fx[1] == 0.0);
  CHECK(s.CountContacts().touching == 0);
}

TEST_CASE("undamped two-sphere collision conserves energy", "[contact][energy]") {
  const double r = 1e-3, e = 1e6, v = 0.01;
  MicroParameters m = Material(e, 0.0);
  PhysicsModel model = SingleMaterialModel(m);
  const double mass = 2650 * 4.0 / 3.0 * M_PI * r * r * r;
  const double kn = LinearNormalStiffness(r, r, e);
  const double dt = 0.01 * std::sqrt(mass / kn);
  DemSystem s = TwoSpheres(r, r, 2 * r + 2 * v * dt, model, true, dt);
  auto& p = s.particles();
  p.vx[0] = v;
  p.vx[1] = -v;
  const double e0 = s.KineticEnergy();
  double emin = e0, emax = e0;
  double max_overlap = 0;
  for (int k = 0; k < 2000; ++k) {
    // Leapfrog velocities live at half steps: compare the energy at x_n with
    // the kinetic energy of v_n = (v_{n-1/2} + v_{n+1/2}) / 2.
    const double pe = s.StrainEnergy();
    const double va = p.vx[0], vb = p.vx[1];
    s.Step();
    const double u0 = 0.5 * (va + p.vx[0]), u1 = 0.5 * (vb + p.vx[1]);
    const double total = pe + 0.5 * p.mass[0] * (u0 * u0 + u1 * u1);
    emin = std::min(emin, total);
    emax = std::max(emax, total);
    const size_t i = IndexOf(s, 0), j = IndexOf(s, 1);
    max_overlap = std::max(max_overlap, 2 * r - (p.x[j] - p.x[i]));
  }
  // Elastic rebound: same kinetic energy, velocities reversed.
  CHECK(s.KineticEnergy() == Approx(e0).epsilon(0.01));
  CHECK(p.vx[IndexOf(s, 0)] == Approx(-v).epsilon(0.01));
  // Total energy during contact stays within 1%.
  CHECK((emax - emin) / e0 < 0.01);
  // Peak overlap of a linear spring with reduced mass m/2: v_rel sqrt(m/2 / kn).
  CHECK(max_overlap == Approx(2 * v * std::sqrt(0.5 * mass / kn)).epsilon(0.01));
}

TEST_CASE("shear force grows with ks and slides at mu Fn", "[contact]") {
  const double r = 1e-3, e = 1e6, overlap = 2e-6, mu = 0.4, v = 1e-3;
  PhysicsModel model = SingleMaterialModel(Material(e, mu));
  DemSystem s = TwoSpheres(r, r, 2 * r - overlap, model, false, 1e-6);
  auto& p = s.particles();
  const size_t j = IndexOf(s, 1);
  p.vy[j] = v;
  const double kn = LinearNormalStiffness(r, r, e), ks = kn / 1.5;
  const double fn = kn * overlap;
  // Elastic phase: each step adds ks v dt (the prescribed velocity enters from
  // the first step).
  for (int k = 0; k < 5; ++k) s.Step();
  {
    // Tangential part of the force, in the geometry it was computed in (one
    // step before the prescribed move that followed it).
    const size_t i = IndexOf(s, 0);
    const Vec3 d{p.x[j] - p.x[i], p.y[j] - p.y[i] - v * 1e-6, p.z[j] - p.z[i]};
    const Vec3 n = (1.0 / Norm(d)) * d;
    const Vec3 f{p.fx[i], p.fy[i], p.fz[i]};
    CHECK(Norm(f - Dot(f, n) * n) == Approx(ks * v * 5e-6).epsilon(1e-6));
  }
  // Far past the slip displacement mu Fn / ks the force stays at mu Fn.
  const int slip_steps = static_cast<int>(mu * fn / ks / (v * 1e-6)) + 50;
  for (int k = 0; k < slip_steps; ++k) s.Step();
  const size_t i = IndexOf(s, 0);
  const double ft = std::hypot(p.fy[i], p.fz[i]);
  const double fnow = -p.fx[i];  // normal force at the current (slightly tilted) geometry
  CHECK(ft == Approx(mu * std::fabs(fnow)).epsilon(2e-3));
  CHECK(s.CountContacts().sliding == 1);
}

TEST_CASE("rolling resistance moment is kr theta, capped at mu_r R Fn", "[contact][effects]") {
  const double r = 1e-3, e = 1e6, overlap = 2e-6, mur = 0.1, w = 1.0;
  MicroParameters m = Material(e, 0.5);
  PhysicsModel model = SingleMaterialModel(m);
  ApplyEffects({{"rolling_resistance", {{"friction", mur}}}}, model);
  DemSystem s = TwoSpheres(r, r, 2 * r - overlap, model, false, 1e-6);
  auto& p = s.particles();
  // Counter-rotation: rolling without slip at the contact point.
  p.wz[IndexOf(s, 0)] = -w;
  p.wz[IndexOf(s, 1)] = w;
  const double kn = LinearNormalStiffness(r, r, e), ks = kn / 1.5;
  const double rr = r * r / (2 * r), kr = ks * rr * rr;
  for (int k = 0; k < 4; ++k) s.Step();
  // Relative rotation 2 w per unit time, one increment per step.
  CHECK(p.tz[IndexOf(s, 1)] == Approx(-kr * 2 * w * 4e-6).epsilon(1e-6));
  for (int k = 0; k < 20000; ++k) s.Step();
  CHECK(std::fabs(p.tz[IndexOf(s, 1)]) == Approx(mur * rr * kn * overlap).epsilon(1e-6));
}

TEST_CASE("platen friction caps the shear on a platen at mu_p Fn", "[walls][effects]") {
  const double r = 1e-3, e = 1e6, overlap = 2e-6, mup = 0.3;
  PhysicsModel model = SingleMaterialModel(Material(e, 0.5));
  ApplyEffects({{"platen_friction", {{"friction", mup}}}}, model);
  ParticleData pd;
  pd.Add(0, 0, r - overlap, r, 2650);
  pd.fixed[0] = 1;
  pd.vx[0] = 1e-3;
  CylinderCell c = FarWalls();
  c.bottom.position = 0;
  SystemOptions o;
  o.timestep = 1e-6;
  DemSystem s(std::move(pd), model, c, o);
  for (int k = 0; k < 20000; ++k) s.Step();
  const double kw = WallNormalStiffness(r, e);
  CHECK(s.particles().fz[0] == Approx(kw * overlap));
  CHECK(s.particles().fx[0] == Approx(-mup * kw * overlap).epsilon(1e-6));
  // Frictionless by default: no shear.
  DemSystem plain = [&] {
    ParticleData q;
    q.Add(0, 0, r - overlap, r, 2650);
    q.fixed[0] = 1;
    q.vx[0] = 1e-3;
    return DemSystem(std::move(q), SingleMaterialModel(Material(e, 0.5)), c, o);
  }();
  plain.Run(100);
  CHECK(plain.particles().fx[0] == 0.0);
}

TEST_CASE("viscous_damping: a collision rebounds with e = exp(-pi beta / sqrt(1 - beta^2))",
          "[contact][effects]") {
  for (double beta : {0.1, 0.3}) {
    const double r = 1e-3, e = 1e6, v = 0.01;
    PhysicsModel model = SingleMaterialModel(Material(e, 0.0));
    ApplyEffects({{"viscous_damping", {{"critical_ratio", beta}}}}, model);
    const double mass = 2650 * 4.0 / 3.0 * M_PI * r * r * r;
    const double dt = 0.002 * std::sqrt(mass / LinearNormalStiffness(r, r, e));
    DemSystem s = TwoSpheres(r, r, 2 * r + 2 * v * dt, model, true, dt);
    auto& p = s.particles();
    p.vx[0] = v;
    p.vx[1] = -v;
    for (int k = 0; k < 20000; ++k) s.Step();
    const double rebound = p.vx[IndexOf(s, 1)] - p.vx[IndexOf(s, 0)];
    INFO("beta " << beta);
    CHECK(rebound / (2 * v) ==
          Approx(std::exp(-M_PI * beta / std::sqrt(1 - beta * beta))).epsilon(0.01));
  }
}

TEST_CASE("suction_cohesion: F = s pi min(R)^2 up to a gap of 0.05 min(R), none beyond",
          "[contact][effects]") {
  const double r = 1e-3, s = 5e3, e = 1e6;
  PhysicsModel model = SingleMaterialModel(Material(e, 0.0));
  ApplyEffects({{"suction_cohesion", {{"suction", s}}}}, model);
  const double fcap = s * M_PI * r * r;
  auto force_on_first = [&](double gap) {
    DemSystem sys = TwoSpheres(r, r, 2 * r + gap, model, false, 1e-7);
    sys.Step();
    return sys.particles().fx[IndexOf(sys, 0)];
  };
  CHECK(force_on_first(0.02 * r) == Approx(fcap));  // pulled towards the other
  CHECK(force_on_first(0.049 * r) == Approx(fcap));
  CHECK(force_on_first(0.08 * r) == 0.0);  // meniscus broken
  const double overlap = 1e-6;             // touching: spring minus suction
  CHECK(force_on_first(-overlap) == Approx(-LinearNormalStiffness(r, r, e) * overlap + fcap));
}
