// The calibration's stages on a model with known answers (fake_model.h):
// what each stage function takes and gives, without a DEM run.
#include <catch2/catch.hpp>
#include <cmath>

#include "calibrate/calibration/calibration_stages.h"
#include "calibrate/model_parameters.h"
#include "fake_model.h"

using namespace demcal;
using namespace demcal::fake;
using Catch::Matchers::Contains;

namespace {

// The clay stage freeing the two parameters the closed form depends on,
// started away from the truth.
CalibrationConfig FakeConfig() {
  CalibrationConfig c = DefaultCalibrationConfig();
  StageConfig& k = c.stage.at("clay");
  k.free = {"clay.friction", "clay.effective_modulus"};
  k.optimizer.global = "none";
  k.optimizer.ceres_iterations = 8;
  k.optimizer.derivative_step = 0.01;
  c.space.Find("clay.friction")->value = 0.5;
  c.space.Find("clay.effective_modulus")->value = 0.8e8;
  c.robustness_seeds = {2, 3};
  return c;
}

}  // namespace

TEST_CASE("calibration stages: a fit stage recovers the closed form's parameters") {
  const CalibrationConfig c = FakeConfig();
  const LabData lab = FakeRecordings(0, 0);
  FitStageInput in;
  in.config = &c;
  in.stage = &c.stage.at("clay");
  in.lab = &lab;
  const TensileTarget none;
  in.tensile = &none;
  in.space = c.space;
  in.packing_clay = ParamsFromSpace(c.space).clay;
  in.history_offset = 5;
  FakeModel model;
  std::vector<std::string> said;
  const FitStageOutput out =
      RunFitStage(in, model, [&](const std::string& m) { said.push_back(m); });
  CHECK(out.space.FreeCount() == 0);
  CHECK(out.space.Find("clay.friction")->value == Approx(kTrueFriction).epsilon(0.02));
  CHECK(out.space.Find("clay.effective_modulus")->value == Approx(kTrueModulus).epsilon(0.05));
  CHECK(out.summary.objective < 0.1 * out.summary.objective_start);
  CHECK(out.summary.dem_runs == model.stats().dem_runs);
  // Every evaluation of the optimiser, not the noise probes.
  REQUIRE(out.history.size() == static_cast<size_t>(out.summary.evaluations));
  CHECK(out.history.front().evaluation == 6);
  // The closed form has no chaos: points 1e-9 apart give the same objective
  // to rounding.
  CHECK(out.summary.objective_noise_sd < 1e-6 * (1 + out.summary.objective));
  CHECK(out.summary.fits.size() == 3);
  CHECK(out.validation.empty());  // not a validation stage
  CHECK_THAT(said.back(), Contains("stage clay done"));
}

TEST_CASE("calibration stages: Calibrate runs the stages in order, with robustness reruns") {
  const CalibrationConfig c = FakeConfig();
  FakeModel model;
  int stage_done = 0;
  const CalibrationSummary s =
      Calibrate(c, FakeRecordings(0, 0), TensileTarget{}, {"clay", "validation"}, model, {},
                [&](const CalibrationSummary& partial) {
                  ++stage_done;
                  CHECK(partial.stages.size() == static_cast<size_t>(stage_done));
                });
  CHECK(stage_done == 2);
  REQUIRE(s.stages.size() == 2);
  CHECK(s.calibrated.Find("clay.friction")->value == Approx(kTrueFriction).epsilon(0.02));
  CHECK(s.start.Find("clay.friction")->value == 0.5);
  REQUIRE(s.validation.size() == 3);
  CHECK(s.peak_order_kept);
  REQUIRE(s.robustness.size() == 3);
  for (const auto& r : s.robustness) {
    CHECK(r.peaks_kpa.size() == 3);  // the calibration seed and two others
    CHECK(r.sd > 0);                 // the packing perturbation
  }
  CHECK(s.packing_mean_seeds == 3);
  CHECK(s.evaluations == s.stages[0].evaluations + s.stages[1].evaluations);
  // A stage the recordings cannot feed is refused before any run.
  FakeModel unused;
  CHECK_THROWS_WITH(
      Calibrate(c, FakeRecordings(0, 0), TensileTarget{}, {"clay", "interface"}, unused, {}, {}),
      Contains("reinforced tests"));
  CHECK(unused.stats().dem_runs == 0);
}

TEST_CASE("calibration stages: a parameter the fit presses against a bound is flagged and said") {
  // The friction's search range ends below the truth: the fit stops at the
  // bound, as a calibration does when the friction stands in for physics
  // the model leaves out.
  CalibrationConfig c = FakeConfig();
  c.space.Find("clay.friction")->upper = 0.7 * kTrueFriction;
  c.space.Find("clay.friction")->value = 0.5 * kTrueFriction;
  FakeModel model;
  std::vector<std::string> said;
  const CalibrationSummary s = Calibrate(c, FakeRecordings(0, 0), TensileTarget{}, {"clay"}, model,
                                         [&](const std::string& m) { said.push_back(m); }, {});
  REQUIRE(s.stages.size() == 1);
  REQUIRE(s.stages[0].compensation.size() >= 1);
  CHECK(s.stages[0].compensation[0].parameter == "clay.friction");
  CHECK_THAT(s.stages[0].compensation[0].reason, Contains("at the upper bound"));
  bool logged = false;
  for (const auto& m : said) logged = logged || m.find("may stand in for physics") != m.npos;
  CHECK(logged);
  // At the truth, inside its range: nothing flagged.
  FakeModel model2;
  const CalibrationSummary ok =
      Calibrate(FakeConfig(), FakeRecordings(0, 0), TensileTarget{}, {"clay"}, model2, {}, {});
  CHECK(ok.stages[0].compensation.empty());
}

TEST_CASE("the cost estimate deals each batch's runs longest first to the least loaded worker",
          "[calibration][cost]") {
  // {3, 2, 2, 1} on two workers: 3 | 2 + 2, then the 1 after the 3: 4.
  CHECK(EstimatedWallTime({{3, 2, 2, 1}}, 2) == 4);
  CHECK(EstimatedWallTime({{3, 2, 2, 1}}, 1) == 8);   // one worker: the sum
  CHECK(EstimatedWallTime({{3, 2, 2, 1}}, 10) == 3);  // more workers than runs: the longest
  // Batches do not overlap: every worker waits at a batch's end.
  CHECK(EstimatedWallTime({{3, 2, 2, 1}, {5}}, 2) == 9);
  CHECK(EstimatedWallTime({}, 4) == 0);
  CHECK_THROWS_WITH(EstimatedWallTime({{1}}, 0), Contains("workers"));
}
