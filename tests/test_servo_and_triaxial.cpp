// Servo walls, packing, determinism and a small triaxial regression.
#include <catch2/catch.hpp>
#include <cstring>
#include <map>

#include "kernel/effects/effect.h"
#include "kernel/specimen.h"
#include "kernel/triaxial_test.h"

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

TEST_CASE("neutral effect values are bit-identical to the model without them", "[effects]") {
  const Packing& pk = SmallPacking(4);
  const PhysicsModel plain = SingleMaterialModel(MicroParameters{});
  PhysicsModel neutral = plain;
  ApplyEffects({{"rolling_resistance", {{"friction", 0.0}}},
                {"platen_friction", {}},
                {"grid_interface_adhesion", {}}},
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
