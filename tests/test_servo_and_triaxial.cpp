// Servo walls, packing, determinism and a small triaxial regression.
#include <catch2/catch.hpp>
#include <cstring>
#include <map>

#include "kernel/effects/effect.h"
#include "kernel/effects/membrane_restraint.h"
#include "kernel/effects/undrained_pore_pressure.h"
#include "kernel/geogrid.h"
#include "kernel/pair_lanes.h"
#include "kernel/specimen.h"
#include "kernel/triaxial_protocol.h"
#include "test_helpers.h"

using namespace demcal;

namespace {
// Small packings shared by the tests of this file (generated once).
const Packing& SmallPacking(double scale) {
  static std::map<double, Packing> cache;
  auto it = cache.find(scale);
  if (it != cache.end()) return it->second;
  PackingOptions o;
  o.geometry.scale = scale;
  o.seed = 3;
  o.threads = 2;
  return cache[scale] = GeneratePacking(o);
}

TriaxialOptions ShortTest(int threads, double strain) {
  TriaxialOptions o;
  o.axial_strain = strain;
  o.snapshot_strains = {};
  o.system.threads = threads;
  return o;
}
}  // namespace

TEST_CASE("packing reaches the seating stress with about the expected particle count",
          "[packing]") {
  const Packing& p = SmallPacking(4);
  PackingOptions o;
  o.geometry.scale = 4;
  CHECK(p.size() == static_cast<size_t>(std::llround(o.geometry.ExpectedParticles(0.45))));
  CHECK(p.porosity > 0.30);
  CHECK(p.porosity < 0.45);
  for (size_t i = 0; i < p.size(); ++i) {
    CHECK(p.radius[i] >= 0.4e-3 * 4 - 1e-12);
    CHECK(p.radius[i] <= 1.8e-3 * 4 + 1e-12);
  }
}

TEST_CASE("servo walls settle to sigma3 within 1% and hold it", "[servo]") {
  const Packing& pk = SmallPacking(4);
  MicroParameters m;
  DemSystem s(ParticlesFromPacking(pk, m.density), SingleMaterialModel(m), CellFromPacking(pk),
              SystemOptions{});
  const double sigma3 = 100e3;
  for (Wall* w : {&s.cell().bottom, &s.cell().top, &s.cell().side}) {
    w->mode = WallMode::kServo;
    w->target_stress = sigma3;
  }
  s.Run(6000);
  double worst = 0;
  for (int k = 0; k < 40; ++k) {
    s.Run(50);
    worst = std::max(worst, std::fabs(s.cell().AxialStress() / sigma3 - 1));
    worst = std::max(worst, std::fabs(s.cell().RadialStress() / sigma3 - 1));
  }
  CHECK(worst < 0.01);
}

TEST_CASE("ServoSpeed follows v = alpha (F - F_target) / (K dt), capped", "[servo]") {
  ServoOptions o;
  o.alpha = 0.5;
  o.max_speed = 100.0;
  CHECK(ServoSpeed(12.0, 10.0, 1e4, 3, 1e-5, o) == Approx(0.5 * 2.0 / (1e4 * 1e-5)));
  CHECK(ServoSpeed(8.0, 10.0, 1e4, 3, 1e-5, o) == Approx(-10.0));
  CHECK(ServoSpeed(1e6, 10.0, 1e4, 3, 1e-5, o) == 100.0);
  CHECK(ServoSpeed(0.0, 10.0, 0.0, 0, 1e-5, o) == -100.0);  // no contact: close in
}

TEST_CASE("same seed and thread count give bit-identical curves, and threads do not matter",
          "[determinism]") {
  const Packing& pk = SmallPacking(4);
  const PhysicsModel model = SingleMaterialModel(MicroParameters{});
  const TriaxialResult a = RunTriaxial(pk, model, ShortTest(2, 0.01));
  const TriaxialResult b = RunTriaxial(pk, model, ShortTest(2, 0.01));
  const TriaxialResult c = RunTriaxial(pk, model, ShortTest(1, 0.01));
  REQUIRE(a.curve.size() == b.curve.size());
  REQUIRE(a.curve.size() == c.curve.size());
  for (size_t k = 0; k < a.curve.size(); ++k) {
    CHECK(std::memcmp(&a.curve[k].deviator_stress, &b.curve[k].deviator_stress, 8) == 0);
    CHECK(std::memcmp(&a.curve[k].volumetric_strain, &b.curve[k].volumetric_strain, 8) == 0);
    CHECK(std::memcmp(&a.curve[k].deviator_stress, &c.curve[k].deviator_stress, 8) == 0);
  }
  CHECK(a.breaks.size() == c.breaks.size());
}

TEST_CASE("threads' runs of force blocks change no bit: 1, 2 and 3 threads on several blocks",
          "[determinism]") {
  // Each rebuild cuts the 512-particle force blocks into one run per thread
  // by work; with four blocks the cuts fall inside the specimen, and three
  // threads leave a run of one block or an empty one.
  const Packing& pk = SmallPacking(2.5);
  REQUIRE(pk.size() > 3 * 512);
  const PhysicsModel model = SingleMaterialModel(MicroParameters{});
  const TriaxialResult one = RunTriaxial(pk, model, ShortTest(1, 0.004));
  for (const int threads : {2, 3}) {
    for (const bool lanes : {true, false}) {
      INFO(threads << " threads, pair lanes " << lanes);
      TriaxialOptions o = ShortTest(threads, 0.004);
      o.system.pair_lanes = lanes;
      const TriaxialResult r = RunTriaxial(pk, model, o);
      REQUIRE(r.curve.size() == one.curve.size());
      for (size_t k = 0; k < r.curve.size(); ++k) {
        CHECK(std::memcmp(&r.curve[k].deviator_stress, &one.curve[k].deviator_stress, 8) == 0);
        CHECK(std::memcmp(&r.curve[k].volumetric_strain, &one.curve[k].volumetric_strain, 8) == 0);
      }
      CHECK(r.breaks.size() == one.breaks.size());
    }
  }
}

TEST_CASE("the pair lanes give the scalar law's bits: curves, breaks and their order",
          "[determinism]") {
  // A reinforced specimen (batches that mix clay, grid and interface
  // pairs), bonds weak enough to fail in tension and in shear, 3% strain:
  // stepped four pairs at a time on two threads and one pair at a time on one.
  MicroParameters clay;
  clay.bond_tensile_strength = 20e3;
  clay.bond_cohesion = 10e3;
  const PhysicsModel model = ReinforcedModel(clay, DefaultGeogridParameters(), 0.5);
  TriaxialOptions lanes = ShortTest(2, 0.03);
  lanes.layers = 1;
  TriaxialOptions scalar = ShortTest(1, 0.03);
  scalar.layers = 1;
  scalar.system.pair_lanes = false;
  const bool baseline = GENERATE(false, true);  // AVX2 (where present), plain x86-64
  ForceBaselinePairLanes(baseline);
  INFO("lanes built for " << (PairLanesUseAvx2() ? "AVX2" : "plain x86-64"));
  const TriaxialResult a = RunTriaxial(SmallPacking(4), model, lanes);
  ForceBaselinePairLanes(false);
  const TriaxialResult b = RunTriaxial(SmallPacking(4), model, scalar);
  REQUIRE(a.curve.size() == b.curve.size());
  for (size_t k = 0; k < a.curve.size(); ++k) {
    CHECK(std::memcmp(&a.curve[k].deviator_stress, &b.curve[k].deviator_stress, 8) == 0);
    CHECK(std::memcmp(&a.curve[k].volumetric_strain, &b.curve[k].volumetric_strain, 8) == 0);
  }
  REQUIRE(a.breaks.size() == b.breaks.size());
  size_t tensile = 0, shear = 0;
  for (size_t k = 0; k < a.breaks.size(); ++k) {
    CHECK(a.breaks[k].step == b.breaks[k].step);
    CHECK(a.breaks[k].tag_i == b.breaks[k].tag_i);
    CHECK(a.breaks[k].tag_j == b.breaks[k].tag_j);
    CHECK(a.breaks[k].mode == b.breaks[k].mode);
    tensile += a.breaks[k].mode == BondFailure::kTensile;
    shear += a.breaks[k].mode == BondFailure::kShear;
  }
  CHECK(tensile > 0);  // both failure modes were exercised
  CHECK(shear > 0);
}

TEST_CASE("the pair lanes give the scalar law's bits on contacts that turn fast and slide",
          "[determinism]") {
  // Particles of prescribed velocity: 1 orbits 0 at 0.01 rad per step (the
  // exact root of RotateIntoPlane, not its series, for the bond's and the
  // contact's histories), 2 spins against 0 (Coulomb slip), 3 approaches
  // 0 (a new contact), 4 leaves 0 (a contact that opens); bonded where
  // they start within 5% of a radius.
  const double r = 1e-3, dt = 1e-6;
  ParticleData p;
  p.Add(0, 0, 0, r, 2650);
  p.Add(1.98 * r, 0, 0, r, 2650);
  p.Add(0, 1.99 * r, 0, r, 2650);
  p.Add(0, 0, 2.2 * r, r, 2650);
  p.Add(-1.99 * r, 0, 0, r, 2650);
  for (size_t i = 0; i < p.size(); ++i) p.fixed[i] = 1;
  p.vy[1] = 0.01 * 1.98 * r / dt;
  p.wz[2] = 500;  // slides after ~10 steps
  p.vz[3] = -0.01;
  p.vx[4] = -0.01;
  MicroParameters m = demcal::testing::Material(1e7, 0.3);
  m.bond_effective_modulus = 1e7;
  m.bond_tensile_strength = 1e9;
  m.bond_cohesion = 1e9;
  const bool baseline = GENERATE(false, true);
  auto run = [&](bool lanes) {
    SystemOptions o;
    o.timestep = dt;
    o.pair_lanes = lanes;
    DemSystem s(p, SingleMaterialModel(m), demcal::testing::FarWalls(), o);
    s.InstallBonds(0.05);
    ForceBaselinePairLanes(baseline && lanes);
    s.Run(40);
    ForceBaselinePairLanes(false);
    return s;
  };
  const DemSystem a = run(true), b = run(false);
  INFO("lanes built for " << (baseline ? "plain x86-64" : "AVX2 where present"));
  REQUIRE(a.pairs().pairs() == b.pairs().pairs());
  size_t bonded = 0, touching = 0, sliding = 0;
  for (size_t k = 0; k < a.pairs().pairs(); ++k) {
    CHECK(a.pairs().flags[k] == b.pairs().flags[k]);
    CHECK(std::memcmp(&a.pairs().state[k], &b.pairs().state[k], sizeof(ContactState)) == 0);
    bonded += (a.pairs().flags[k] & kBonded) != 0;
    touching += (a.pairs().flags[k] & kTouching) != 0;
    sliding += (a.pairs().flags[k] & kSliding) != 0;
  }
  CHECK(bonded >= 1);
  CHECK(touching >= 2);
  CHECK(sliding >= 1);
  for (size_t i = 0; i < a.particles().size(); ++i) {
    CHECK(std::memcmp(&a.particles().fx[i], &b.particles().fx[i], 8) == 0);
    CHECK(std::memcmp(&a.particles().tz[i], &b.particles().tz[i], 8) == 0);
  }
}

TEST_CASE("neutral effect values are bit-identical to the model without them", "[effects]") {
  const Packing& pk = SmallPacking(4);
  const PhysicsModel plain = SingleMaterialModel(MicroParameters{});
  PhysicsModel neutral = plain;
  ApplyEffects({{"rolling_resistance", {{"friction", 0.0}}},
                {"platen_friction", {}},
                {"grid_interface_adhesion", {}},
                {"membrane_restraint", {}},
                {"undrained_pore_pressure", {}},
                {"bond_strength_scatter", {}},
                {"viscous_damping", {}},
                {"suction_cohesion", {}},
                {"grid_interface_suction", {}}},
               neutral);
  PhysicsModel on = plain;
  ApplyEffects({{"platen_friction", {{"friction", 0.5}}}}, on);
  const TriaxialResult a = RunTriaxial(pk, plain, ShortTest(2, 0.01));
  const TriaxialResult b = RunTriaxial(pk, neutral, ShortTest(2, 0.01));
  const TriaxialResult c = RunTriaxial(pk, on, ShortTest(2, 0.01));
  REQUIRE(a.curve.size() == b.curve.size());
  for (size_t k = 0; k < a.curve.size(); ++k)
    CHECK(std::memcmp(&a.curve[k].deviator_stress, &b.curve[k].deviator_stress, 8) == 0);
  CHECK(c.curve.back().deviator_stress != a.curve.back().deviator_stress);
}

TEST_CASE("a geogrid-only effect at its typical strength leaves a plain test bit-identical",
          "[effects]") {
  // Why runners may drop these effects from plain tests (EffectsActingOn):
  // checked with and without the soil's own suction, whose pair-loop branch
  // grid_interface_suction would otherwise switch on.
  const Packing& pk = SmallPacking(4);
  int flagged = 0;
  for (const bool moist : {false, true}) {
    PhysicsModel plain = SingleMaterialModel(MicroParameters{});
    if (moist) ApplyEffects({{"suction_cohesion", {{"suction", 2e4}}}}, plain);
    const TriaxialResult a = RunTriaxial(pk, plain, ShortTest(2, 0.01));
    for (const auto& e : EffectTable()) {
      if (!e.geogrid_only) continue;
      ++flagged;
      PhysicsModel with = plain;
      const EffectParameter& q = e.parameters.front();
      ApplyEffects({{e.name, {{q.name, q.neutral + q.typical}}}}, with);
      CHECK(std::memcmp(&with.pair, &plain.pair, sizeof(plain.pair)) != 0);  // it does act
      const TriaxialResult b = RunTriaxial(pk, with, ShortTest(2, 0.01));
      REQUIRE(a.curve.size() == b.curve.size());
      for (size_t k = 0; k < a.curve.size(); ++k) {
        INFO(e.name << " moist " << moist << " point " << k);
        CHECK(std::memcmp(&a.curve[k].deviator_stress, &b.curve[k].deviator_stress, 8) == 0);
        CHECK(std::memcmp(&a.curve[k].volumetric_strain, &b.curve[k].volumetric_strain, 8) == 0);
      }
    }
  }
  CHECK(flagged == 4);  // grid_interface_adhesion and grid_interface_suction, twice
  const std::vector<EffectRequest> rq = {{"grid_interface_suction", {{"suction", 5e4}}},
                                         {"platen_friction", {{"friction", 0.2}}}};
  CHECK(EffectsActingOn(rq, 0).size() == 1);
  CHECK(EffectsActingOn(rq, 0).front().name == "platen_friction");
  CHECK(EffectsActingOn(rq, 2).size() == 2);
}

TEST_CASE("membrane_restraint: E_m t_m (R - R0) / (R0 R), held by the side wall and added to q",
          "[effects]") {
  CHECK(MembraneRadialStress(420, 0.03, 0.03) == 0.0);
  CHECK(MembraneRadialStress(420, 0.03, 0.029) == 0.0);  // slack membrane
  CHECK(MembraneRadialStress(420, 0.03, 0.0303) == Approx(420 * 0.0003 / (0.03 * 0.0303)));
  PhysicsModel m = SingleMaterialModel(MicroParameters{});
  ApplyEffects({{"membrane_restraint", {{"modulus_thickness", 3000.0}}}}, m);
  const TriaxialResult r = RunTriaxial(SmallPacking(4), m, ShortTest(2, 0.04));
  const CurvePoint& last = r.curve.back();
  // The specimen bulged (dilatant shear, volume constant-ish, height down 4%).
  REQUIRE(last.membrane_stress > 0);
  // The side wall tracks sigma3 plus the membrane within the servo's band.
  CHECK(last.confining_stress == Approx(100e3 + last.membrane_stress).epsilon(0.03));
  // The recorded q is sigma_a - sigma_cell.
  CHECK(last.deviator_stress ==
        Approx(last.axial_stress - last.confining_stress + last.membrane_stress).epsilon(1e-12));
}

TEST_CASE("undrained_pore_pressure: u = (K_w/n) eps_v lowers the side wall to sigma3 - u",
          "[effects]") {
  CHECK(PorePressureOfVolumeChange(2e7, 0.001) == Approx(2e4));
  PhysicsModel m = SingleMaterialModel(MicroParameters{});
  ApplyEffects({{"undrained_pore_pressure", {{"fluid_modulus_over_porosity", 2e6}}}}, m);
  const TriaxialResult r = RunTriaxial(SmallPacking(4), m, ShortTest(2, 0.04));
  bool contracted = false;
  for (const CurvePoint& p : r.curve) {
    CHECK(p.pore_pressure == Approx(2e6 * p.volumetric_strain).margin(1e-9));
    contracted = contracted || p.volumetric_strain > 1e-3;
  }
  REQUIRE(contracted);  // the loose bonded clay contracts at first
  const CurvePoint& last = r.curve.back();
  CHECK(last.confining_stress ==
        Approx(std::max(0.0, 100e3 - last.pore_pressure)).epsilon(0.03).margin(1e3));
}

TEST_CASE("a loading ramp starts the platens from rest and removes the start-up stress wave",
          "[triaxial]") {
  // Three times the default inertial number: the platen speed of the study's
  // scale on this small packing, where an abrupt start sends a wave of about
  // rho c v through the specimen ahead of the quasi-static response.
  const Packing& pk = SmallPacking(3);
  MicroParameters stiff;  // the calibrated clay's contact modulus: a fast wave
  stiff.effective_modulus = 1e8;
  const PhysicsModel model = SingleMaterialModel(stiff);
  TriaxialOptions abrupt = ShortTest(2, 0.01);
  abrupt.target_inertial_number = 2.4e-3;
  TriaxialOptions ramped = abrupt;
  ramped.loading_ramp_strain = 0.002;
  const TriaxialResult a = RunTriaxial(pk, model, abrupt);
  const TriaxialResult b = RunTriaxial(pk, model, ramped);
  CHECK(a.loading_ramp_strain == 0);
  CHECK(b.loading_ramp_strain == 0.002);
  REQUIRE(a.strain_rate == b.strain_rate);

  // Kinematics of a linear speed ramp over T = 2 eps_r / rate: strain
  // rate t^2 / (2T) during it, eps_r + rate (t - T) after it.
  const double rate = b.strain_rate, T = 2 * 0.002 / rate;
  int during = 0, after = 0;
  for (const CurvePoint& p : b.curve) {
    const double expected =
        p.time < T ? rate * p.time * p.time / (2 * T) : 0.002 + rate * (p.time - T);
    CHECK(p.axial_strain == Approx(expected).epsilon(0.01).margin(2 * rate * b.timestep));
    (p.time < T ? during : after) += 1;
  }
  CHECK(during > 10);
  CHECK(after > 10);
  // Without the ramp the strain grows linearly from the first step.
  for (const CurvePoint& p : a.curve)
    CHECK(p.axial_strain == Approx(rate * p.time).epsilon(0.01).margin(2 * rate * a.timestep));

  auto q_at = [](const TriaxialResult& r, double strain) {
    for (size_t k = 1; k < r.curve.size(); ++k)
      if (r.curve[k].axial_strain >= strain) {
        const CurvePoint &p = r.curve[k - 1], &n = r.curve[k];
        return p.deviator_stress + (strain - p.axial_strain) / (n.axial_strain - p.axial_strain) *
                                       (n.deviator_stress - p.deviator_stress);
      }
    return r.curve.back().deviator_stress;
  };
  double abrupt_early_max = 0;
  for (const CurvePoint& p : a.curve)
    if (p.axial_strain <= 0.0005) abrupt_early_max = std::max(abrupt_early_max, p.deviator_stress);
  // Abrupt: a spike in the first 0.05% (measured 69 kPa), falling by 0.2%
  // (36 kPa) while the specimen hardens: a wave, not the material.
  CHECK(abrupt_early_max > 2 * q_at(b, 0.0005));
  CHECK(q_at(a, 0.002) < 0.8 * abrupt_early_max);
  // Ramped: rising from rest (7, 17, 33 kPa at 0.01, 0.05, 0.2%).
  CHECK(q_at(b, 0.0001) < q_at(b, 0.0005));
  CHECK(q_at(b, 0.0005) < q_at(b, 0.002));
  // Long after the ramp both are the specimen's quasi-static response.
  CHECK(q_at(b, 0.01) == Approx(q_at(a, 0.01)).epsilon(0.10));

  // A ramp that is negative or takes half the test is refused by name.
  for (double bad : {-0.001, 0.005}) {
    TriaxialOptions o = ramped;
    o.loading_ramp_strain = bad;
    std::string error;
    CHECK_FALSE(o.IsValid(&error));
    CHECK(error.find("loading ramp strain") != std::string::npos);
  }
}
