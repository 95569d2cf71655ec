// The diagnosis' steps one by one, on a model with known answers: a fake
// ModelEvaluator whose curves are closed-form in the clay friction and
// modulus and in two effects of distinct shapes, plus a seed-dependent
// "packing" perturbation. The steps see it exactly as they see the DEM
// (calibrate/model_evaluator.h), so these tests pin the statistics and the
// bookkeeping without a DEM run.
#include <algorithm>
#include <catch2/catch.hpp>
#include <cmath>
#include <map>
#include <random>
#include <set>

#include "calibrate/diagnosis/diagnosis.h"
#include "calibrate/diagnosis/diagnosis_steps.h"
#include "calibrate/diagnosis/next_test.h"
#include "calibrate/model_evaluator.h"
#include "fake_model.h"
#include "objectives/hold_out.h"

using namespace demcal;
using namespace demcal::fake;
using Catch::Matchers::Contains;

namespace {

DiagnosisOptions FakeOptions() {
  DiagnosisOptions o;
  o.free = {"clay.friction", "clay.effective_modulus"};
  o.effects = {"rolling_resistance", "platen_friction"};
  o.use_volumetric = false;
  return o;
}

}  // namespace

TEST_CASE("diagnosis steps: the problem pins the calibrated point and lists the candidates") {
  const LabData lab = FakeRecordings(0, 0);
  const DiagnosisProblem p = PrepareDiagnosis(lab, AtTruth(), FakeOptions());
  CHECK(p.free == std::vector<std::string>{"clay.friction", "clay.effective_modulus"});
  REQUIRE(p.candidates.size() == 2);
  CHECK(p.candidates[0]->name == "rolling_resistance");  // in the table's order
  CHECK(p.space.FreeCount() == 0);
  // The pinned unit coordinates map back to the file's values exactly.
  ParameterSpace s = p.space;
  s.SetFree(p.free);
  CHECK(s.FromUnit(UnitStart(s, p.unit)) == std::vector<double>{kTrueFriction, kTrueModulus});
  // The pre-screen's tests: the middle sigma3.
  REQUIRE(p.screen_tests.size() == 1);
  CHECK(p.screen_lab.tests[0].sigma3_kpa == 100);
  ModelParameters with = AtTruth();
  with.effects = {{"platen_friction", {{"friction", 0.2}}}};
  CHECK_THROWS_WITH(PrepareDiagnosis(lab, with, FakeOptions()), Contains("already on"));
}

TEST_CASE("diagnosis steps: locate flags the window that differs and no other") {
  const LabData lab = FakeRecordings(0, 0, 12.0);
  const DiagnosisProblem p = PrepareDiagnosis(lab, AtTruth(), FakeOptions());
  FakeModel model;
  ResidualEvaluator ev(p, model);
  const LocateResult l = Locate(p, ev, {});
  CHECK(ev.evaluations() == 1 + 4);  // the model, then each noise seed
  CHECK(model.stats().dem_runs == 3 * 5);
  REQUIRE(l.base.r.size() == 3 * 31);
  // The window that differs stands out; under the null a window exceeds
  // z = 2 against a variance from four realisations with P(|t_4| > 2) =
  // 0.12, so about 1.3 of the other 11 do (locate's flags are a screen, not
  // a test: docs/diagnosis.md).
  int flagged = 0;
  double dip_z = 0, other_z = 0;
  for (const auto& w : l.windows) {
    const double z = std::fabs(w.mean_residual_kpa) / w.noise_kpa;
    if (w.sigma3_kpa == 100 && w.window == "initial") {
      CHECK(w.exceeds);
      CHECK(w.mean_residual_kpa > 6);  // simulation - recording
      dip_z = z;
    } else {
      flagged += w.exceeds;
      other_z = std::max(other_z, z);
    }
  }
  CHECK(dip_z > 2 * other_z);
  CHECK(flagged <= 3);
  // The noise model: every point weighted, four realisations.
  CHECK(l.noise.realisations.size() == 4);
  CHECK(l.noise.weight.minCoeff() > 0);
  CHECK(std::isfinite(l.bic_before));
}

TEST_CASE(
    "diagnosis steps: a concealed effect is named by the score test, its strength estimated") {
  const LabData lab = FakeRecordings(0.2, 0);
  const DiagnosisProblem p = PrepareDiagnosis(lab, AtTruth(), FakeOptions());
  FakeModel model;
  ResidualEvaluator ev(p, model);
  const LocateResult l = Locate(p, ev, {});
  const Fingerprints fp = TakeFingerprints(p, l, ev, {});
  CHECK(fp.chaos_rms_kpa < 1e-4);  // the closed form has no chaos: rounding only
  REQUIRE(fp.free_jacobian.cols() == 2);
  const std::vector<CandidateScore> ranking = ScoreCandidates(p, l, fp, l.base.r, {});
  REQUIRE(ranking.size() == 2);
  CHECK(ranking[0].effect == "rolling_resistance");
  CHECK(ranking[0].admissible);
  CHECK(ranking[0].p_value < 1e-6);
  // The model is linear in the effect: the linearised estimate is the truth
  // up to the noise.
  CHECK(ranking[0].estimate == Approx(0.2).epsilon(0.15));
  CHECK(std::fabs(ranking[0].estimate - 0.2) < 3 * ranking[0].estimate_se);
  // Without the effect, no candidate is significant.
  const LabData plain = FakeRecordings(0, 0);
  const DiagnosisProblem p0 = PrepareDiagnosis(plain, AtTruth(), FakeOptions());
  FakeModel model0;
  ResidualEvaluator ev0(p0, model0);
  const LocateResult l0 = Locate(p0, ev0, {});
  const Fingerprints fp0 = TakeFingerprints(p0, l0, ev0, {});
  for (const auto& c : ScoreCandidates(p0, l0, fp0, l0.base.r, {})) CHECK(c.p_value > 0.01);
}

TEST_CASE("diagnosis steps: an effect is kept only where its profile excludes its absence") {
  // BIC treats the noise as known; the profile's critical value counts the
  // few packings it was measured on. An interval that includes the neutral
  // value (or every strength) does not establish the effect, whatever BIC.
  ProfiledInterval v;
  v.method = "profile";
  v.lo = 0.1;
  v.hi = 0.4;
  CHECK(AbsenceExcluded(v));
  v.open_below = true;
  v.lo = 0;
  CHECK(!AbsenceExcluded(v));
  v.open_below = false;
  v.open_above = true;  // not bounded above, but its absence is excluded
  CHECK(AbsenceExcluded(v));
  v.method = "not bounded: every strength fits";
  CHECK(!AbsenceExcluded(v));
  v.method = "none: profile_points = 0";  // no profile: BIC alone decides
  CHECK(AbsenceExcluded(v));
}

TEST_CASE("diagnosis steps: the model step keeps the effect, refits it and lowers BIC") {
  const LabData lab = FakeRecordings(0.2, 0);
  // The calibration absorbed part of the effect: a higher friction.
  ModelParameters calibrated = AtTruth();
  calibrated.clay.friction = 0.40;
  const DiagnosisProblem p = PrepareDiagnosis(lab, calibrated, FakeOptions());
  FakeModel model;
  ResidualEvaluator ev(p, model);
  const LocateResult l = Locate(p, ev, {});
  const Fingerprints fp = TakeFingerprints(p, l, ev, {});
  const auto ranking = ScoreCandidates(p, l, fp, l.base.r, {});
  REQUIRE(ranking[0].effect == "rolling_resistance");
  const ModelResult m = ModelMissing(p, l, fp, ranking, ev, {});
  REQUIRE(!m.steps.empty());
  const ModelStep& st = m.steps[0];
  CHECK(st.effect == "rolling_resistance");
  CHECK(st.kept);
  CHECK(st.value == Approx(0.2).epsilon(0.1));
  CHECK(st.bic_after < st.bic_before - 2);
  CHECK(st.bic_after < st.bic_null - 2);
  // Its interval from the profile holds the truth and excludes neutral.
  INFO(DescribeInterval(st));
  CHECK(st.interval.method == "profile");
  CHECK(st.interval.profile.size() >= 7);  // null, refit, 5 over the range (+ the ends)
  // On a model linear in the others' unit coordinates their first-order
  // move is their best: nothing to refit, no run for it.
  CHECK(st.interval.refitted_points == 0);
  CHECK(st.interval.lo <= 0.2);
  CHECK(0.2 <= st.interval.hi);
  CHECK(!st.interval.open_below);
  CHECK(!st.interval.open_above);
  CHECK_THAT(DescribeInterval(st), Contains("95% interval") && Contains("from the profile"));
  // And in the user's terms: the curves improve with it.
  CHECK(st.mean_rmse_relative_after < st.mean_rmse_relative_before);
  CHECK(st.disagreement.empty());
  REQUIRE(m.verdict.size() == 1);
  CHECK(m.verdict[0].name == "rolling_resistance");
  // The refitted friction returns to the truth the effect had displaced.
  CHECK(m.params_after.clay.friction == Approx(kTrueFriction).epsilon(0.05));
  REQUIRE(m.params_after.effects.size() == 1);
  CHECK(m.params_after.effects[0].values.at("friction") == Approx(st.value));
}

TEST_CASE(
    "diagnosis: the steps end to end through Diagnose, nothing named where nothing is missing") {
  FakeModel model;
  const DiagnosisSummary s = Diagnose(FakeRecordings(0.2, 0), AtTruth(), FakeOptions(), model, {});
  REQUIRE(s.verdict.size() == 1);
  CHECK(s.verdict[0].name == "rolling_resistance");
  CHECK_THAT(s.plain_words, Contains("rolling_resistance"));
  CHECK(s.dem_runs == model.stats().dem_runs);
  CHECK(s.evaluations > 0);
  FakeModel model0;
  const DiagnosisSummary n = Diagnose(FakeRecordings(0, 0), AtTruth(), FakeOptions(), model0, {});
  CHECK(n.verdict.empty());
  CHECK_THAT(n.plain_words, Contains("Nothing is missing"));
}

TEST_CASE("diagnosis steps: an effect is kept only if the curves do not get worse on average") {
  auto fits = [](std::vector<double> rel) {
    std::vector<TestFit> f(rel.size());
    for (size_t i = 0; i < rel.size(); ++i) f[i].rmse_relative = rel[i];
    return f;
  };
  ModelStep st;
  st.fits = fits({0.05, 0.30});  // one curve better, one worse, worse on average
  CHECK_FALSE(CurvesImprove(fits({0.10, 0.20}), &st));
  CHECK(st.mean_rmse_relative_before == Approx(0.15));
  CHECK(st.mean_rmse_relative_after == Approx(0.175));
  CHECK(st.curves_worse == 1);
  st.fits = fits({0.05, 0.22});  // worse on one curve, better on average
  CHECK(CurvesImprove(fits({0.10, 0.20}), &st));
  CHECK(st.curves_worse == 1);
  st.fits = fits({0.05});
  CHECK_THROWS(CurvesImprove(fits({0.10, 0.20}), &st));
}

TEST_CASE("diagnosis steps: the profile's options, and no profile when asked for none") {
  DiagnosisOptions o = FakeOptions();
  std::string error;
  o.profile_points = -1;
  CHECK_FALSE(o.IsValid(&error));
  CHECK_THAT(error, Contains("profile_points"));
  o.profile_points = 5;
  o.interval_level = 1.0;
  CHECK_FALSE(o.IsValid(&error));
  CHECK_THAT(error, Contains("interval_level"));
  o.interval_level = 0.9;
  o.profile_points = 0;
  REQUIRE(o.IsValid(&error));
  FakeModel model;
  ModelParameters calibrated = AtTruth();
  calibrated.clay.friction = 0.40;
  const DiagnosisSummary s = Diagnose(FakeRecordings(0.2, 0), calibrated, o, model, {});
  REQUIRE(!s.steps.empty());
  CHECK(s.steps[0].interval.profile.empty());
  CHECK(s.steps[0].interval.evaluations == 0);
  CHECK_THAT(DescribeInterval(s.steps[0]), Contains("no 90% interval: profile_points = 0"));
}

TEST_CASE("compensation: a free parameter at a bound or implausible is flagged, and said") {
  ParameterSpace s = DefaultParameterSpace();
  s.SetFree({"clay.friction", "clay.effective_modulus", "clay.bond_cohesion"});
  s.Find("clay.friction")->value = 1.19;          // above the plausible 1
  s.Find("clay.effective_modulus")->value = 5e8;  // its upper search bound
  s.Find("clay.bond_cohesion")->value = 5e4;      // inside, plausible
  const auto flags = CompensationFlags(s);
  REQUIRE(flags.size() == 2);
  CHECK(flags[0].parameter == "clay.friction");
  CHECK_THAT(flags[0].reason, Contains("above its plausible 1") && Contains("rolling resistance"));
  CHECK(flags[1].parameter == "clay.effective_modulus");
  CHECK_THAT(flags[1].reason, Contains("at the upper bound of its search range (5e+08 Pa)"));
  s.Find("clay.friction")->value = 0.6;
  s.Find("clay.effective_modulus")->value = 5e7;
  CHECK(CompensationFlags(s).empty());
  // The diagnosis says it in its verdict, not only in a table.
  FakeModel model;
  ModelParameters calibrated = AtTruth();
  calibrated.clay.friction = 1.2;
  const DiagnosisSummary d = Diagnose(FakeRecordings(0.2, 0), calibrated, FakeOptions(), model, {});
  REQUIRE(d.compensation.size() == 1);
  CHECK(d.compensation[0].parameter == "clay.friction");
  CHECK_THAT(d.plain_words, Contains("The calibration left clay.friction = 1.2, above its "
                                     "plausible 1") &&
                                Contains("stands in for physics the model leaves out"));
}

namespace {

// A model where rolling resistance acts almost only as more friction
// (mu + 2 mu_r, and a hump of a twentieth of the fake's): a calibration
// with the friction free absorbs it in an implausible friction.
class MimicModel : public FakeModel {
 public:
  double Q(const DemRequest& rq, double e) const override {
    return Curve(rq.sigma3_kpa, rq.params.clay.friction, rq.params.clay.effective_modulus,
                 EffectValue(rq.effects, "rolling_resistance"),
                 EffectValue(rq.effects, "platen_friction"), rq.seed, e);
  }
  static double Curve(double s3, double mu, double modulus, double mu_r, double mu_p, uint64_t seed,
                      double e) {
    return FakeQ(s3, mu + 2 * mu_r, modulus, mu_r / 20, mu_p, seed, e);
  }
};

LabData MimicRecordings(double mu, double mu_r) {
  return RecordingsOf(
      [&](double s3, double e) { return MimicModel::Curve(s3, mu, kTrueModulus, mu_r, 0, 101, e); },
      7);
}

}  // namespace

TEST_CASE("compensation: an effect the friction absorbed is found with the friction held") {
  // Truth: friction 0.9 with a rolling resistance of 0.1, i.e. an apparent
  // friction of 1.1, which the calibration found (above the plausible 1).
  const LabData lab = MimicRecordings(0.9, 0.1);
  ModelParameters calibrated = AtTruth();
  calibrated.clay.friction = 1.1;
  MimicModel model;
  const DiagnosisSummary s = Diagnose(lab, calibrated, FakeOptions(), model, {});
  INFO(s.plain_words);
  REQUIRE(s.compensation.size() == 1);
  // At the calibrated point the friction mimics it: nothing to find there.
  CHECK(std::find(s.mimicked.begin(), s.mimicked.end(), "rolling_resistance") != s.mimicked.end());
  REQUIRE(s.held.size() == 1);
  CHECK(s.held[0].first == "clay.friction");
  CHECK(s.held[0].second == 1.0);
  REQUIRE(s.held_pass.size() == 1);
  CHECK(s.held_taken);
  REQUIRE(s.verdict.size() == 1);
  CHECK(s.verdict[0].name == "rolling_resistance");
  // With the friction at 1, mu_r = (1.1 - 1) / 2 gives the apparent friction.
  CHECK(s.verdict[0].values.at("friction") == Approx(0.05).epsilon(0.2));
  CHECK(s.params_after.clay.friction == 1.0);
  CHECK_THAT(s.plain_words, Contains("Diagnosed again with clay.friction at 1") &&
                                Contains("This is the verdict") &&
                                Contains("At the calibrated point: "));
  // Not asked for: said, not tested.
  DiagnosisOptions o = FakeOptions();
  o.hold_implausible = false;
  MimicModel model2;
  const DiagnosisSummary n = Diagnose(lab, calibrated, o, model2, {});
  CHECK(n.held_pass.empty());
  CHECK(n.verdict.empty());
  CHECK_THAT(n.plain_words, Contains("the free parameters can mimic rolling_resistance"));
}

TEST_CASE("diagnosis: an effect that does not act on the recordings is not called mimicked") {
  // The closed form ignores suction: its fingerprint is zero.
  DiagnosisOptions o = FakeOptions();
  o.effects.push_back("suction_cohesion");
  o.prescreen_signal_to_chaos = 0;  // scored in full, not stopped by the pre-screen
  FakeModel model;
  const DiagnosisSummary s = Diagnose(FakeRecordings(0.2, 0), AtTruth(), o, model, {});
  const CandidateScore* suction = nullptr;
  for (const auto& c : s.ranking)
    if (c.effect == "suction_cohesion") suction = &c;
  REQUIRE(suction);
  CHECK(!suction->observable);
  CHECK_THAT(suction->not_observable, Contains("does not act on these recordings"));
  CHECK(std::find(s.mimicked.begin(), s.mimicked.end(), "suction_cohesion") == s.mimicked.end());
}

namespace {
// Rolling resistance and platen friction add the same hump (in their sum).
class SameHumpModel : public FakeModel {
 public:
  double Q(const DemRequest& rq, double e) const override {
    return FakeQ(
        rq.sigma3_kpa, rq.params.clay.friction, rq.params.clay.effective_modulus,
        EffectValue(rq.effects, "rolling_resistance") + EffectValue(rq.effects, "platen_friction"),
        0, rq.seed, e);
  }
};
}  // namespace

TEST_CASE("diagnosis: from a calibrated point at a limit, every admissible candidate is refitted") {
  // The modulus at the top of its search range (5e8, flagged) and a hump
  // too small for the score test: both candidates admissible, neither
  // significant.
  const double modulus = 4.99e8, hump = 0.002;
  const LabData lab = RecordingsOf(
      [&](double s3, double e) { return FakeQ(s3, kTrueFriction, modulus, hump, 0, 101, e); }, 3);
  ModelParameters calibrated = AtTruth();
  calibrated.clay.effective_modulus = modulus;
  DiagnosisOptions o = FakeOptions();
  o.hold_implausible = false;
  o.next_tests.clear();
  o.max_effects = 1;
  SameHumpModel model;
  const DiagnosisSummary s = Diagnose(lab, calibrated, o, model, {});
  REQUIRE(s.compensation.size() == 1);
  size_t admissible = 0, significant = 0;
  for (const auto& c : s.ranking) {
    admissible += c.admissible;
    significant += c.admissible && c.p_value < o.alpha;
  }
  std::string scores;
  for (const auto& c : s.ranking)
    scores += c.effect + ": admissible " + std::to_string(c.admissible) + ", estimate " +
              std::to_string(c.estimate) + ", p " + std::to_string(c.p_value) + "; ";
  INFO(scores);
  INFO(admissible << " admissible, " << significant << " significant");
  REQUIRE(admissible == 2);
  REQUIRE(significant == 0);
  REQUIRE(s.steps.size() == 1);
  CHECK(1 + s.steps[0].alternatives.size() ==
        std::min<size_t>(admissible, static_cast<size_t>(o.flagged_refit_candidates)));
  // Nothing kept, but the words say what was tried and why, not a clean bill.
  REQUIRE(!s.steps[0].kept);
  CHECK_THAT(s.plain_words, !Contains("Nothing is missing") && Contains("refitted all the same") &&
                                Contains("Nothing is found beyond the noise"));
  // Off: the significant ones only, up to refit_candidates (1).
  o.flagged_refit_candidates = 0;
  SameHumpModel model2;
  const DiagnosisSummary n = Diagnose(lab, calibrated, o, model2, {});
  if (significant == 0) {
    CHECK(n.steps.empty());
  } else {
    REQUIRE(n.steps.size() == 1);
    CHECK(n.steps[0].alternatives.empty());
  }
  o.flagged_refit_candidates = 9;
  std::string err;
  CHECK(!o.IsValid(&err));
  CHECK_THAT(err, Contains("flagged_refit_candidates"));
}

TEST_CASE("diagnosis: locate and name only says so, and runs no refit") {
  // With max_effects = 0 (demcal diagnose --limits-only) the detection
  // limits are the result; a score test that is not significant must not
  // read as "nothing is missing" when no model step checked it, nor a
  // significant one as found.
  DiagnosisOptions o = FakeOptions();
  o.max_effects = 0;
  o.hold_implausible = false;
  o.next_tests.clear();
  for (const double rolling : {0.0, 0.2}) {
    INFO("concealed rolling " << rolling);
    const LabData lab = FakeRecordings(rolling, 0);
    FakeModel model;
    const DiagnosisSummary s = Diagnose(lab, AtTruth(), o, model, {});
    CHECK(s.steps.empty());
    CHECK(!s.unconverged.found);  // no null refit either
    REQUIRE(!s.ranking.empty());
    for (const auto& c : s.ranking) CHECK(c.detection_limit > 0);
    CHECK_THAT(s.plain_words,
               Contains("Located and named only") && Contains(s.ranking.front().effect) &&
                   !Contains("Nothing is missing") && !Contains("most likely missing"));
    const bool significant = s.ranking.front().admissible && s.ranking.front().p_value < o.alpha;
    CHECK_THAT(s.plain_words, Contains(significant ? ", significant at" : "not significant at"));
    if (rolling > 0) CHECK(significant);
  }
}

TEST_CASE(
    "diagnosis: fingerprints from a coarser scale, residuals, noise and loading ramp at its own") {
  // The cheap scale has more packing noise and a rolling hump 20% larger
  // (a scale discrepancy); every run at the diagnosis' scale is then a base
  // or noise run, and the concealed effect is still named from the cheap
  // fingerprints, its linearised estimate off by about that 20%.
  class TwoScaleModel : public FakeModel {
   public:
    double Q(const DemRequest& rq, double e) const override {
      if (rq.scale == 3) return FakeModel::Q(rq, e);
      DemRequest big = rq;
      for (auto& x : big.effects)
        if (x.name == "rolling_resistance") x.values["friction"] *= 1.2;
      return FakeModel::Q(big, e) + 2 * PackingNoise(rq.sigma3_kpa, rq.seed + 1000, e);
    }
    std::vector<DemResult> Run(const std::vector<DemRequest>& rq) override {
      for (const auto& r : rq) {
        ++runs_at[r.scale];
        ramps.insert(r.loading_ramp_strain);
      }
      return FakeModel::Run(rq);
    }
    std::map<double, int> runs_at;
    std::set<double> ramps;
  };
  const LabData lab = FakeRecordings(0.2, 0);
  DiagnosisOptions o = FakeOptions();
  o.max_effects = 0;
  o.hold_implausible = false;
  o.next_tests.clear();
  TwoScaleModel own;
  const DiagnosisSummary a = Diagnose(lab, AtTruth(), o, own, {});
  o.fingerprint_scale = 4;
  o.fingerprint_seeds = {11, 12};
  o.loading_ramp_strain = 0.002;  // every run starts as the bridge's target runs do
  TwoScaleModel two;
  const DiagnosisSummary b = Diagnose(lab, AtTruth(), o, two, {});
  CHECK(own.runs_at.count(4) == 0);
  CHECK(own.ramps == std::set<double>{0});
  CHECK(two.ramps == std::set<double>{0.002});
  // Base (packing 1) and noise (packings 2-5) on the 3 tests, nothing else.
  CHECK(two.runs_at[3] == 3 * 5);
  // At scale 4 on 2 packings of the 3 tests: the cheap base, 2 free steps
  // and the chaos probe; the 2 candidates first on the pre-screen's 100 kPa
  // test, then on all 3 (this fake has no journal to serve the repeats).
  CHECK(two.runs_at[4] == (4 + 2) * 3 * 2 + 2 * 1 * 2);
  REQUIRE(a.noise_sd_kpa.size() == b.noise_sd_kpa.size());
  for (size_t k = 0; k < a.noise_sd_kpa.size(); ++k) CHECK(a.noise_sd_kpa[k] == b.noise_sd_kpa[k]);
  REQUIRE(!b.ranking.empty());
  REQUIRE(a.ranking.front().effect == "rolling_resistance");
  CHECK(b.ranking.front().effect == "rolling_resistance");
  CHECK(b.ranking.front().p_value < o.alpha);
  const double ratio = b.ranking.front().estimate / a.ranking.front().estimate;
  CHECK(ratio == Approx(1 / 1.2).epsilon(0.1));
  std::string err;
  o.fingerprint_scale = 2;  // finer than the diagnosis' own
  CHECK(!o.IsValid(&err));
  CHECK_THAT(err, Contains("finer than scale"));
  o.fingerprint_scale = 0;
  CHECK(!o.IsValid(&err));
  CHECK_THAT(err, Contains("fingerprint_seeds needs fingerprint_scale"));
  o.fingerprint_seeds.clear();
  o.loading_ramp_strain = 0.1;  // more than half the test's 15%
  CHECK(!o.IsValid(&err));
  CHECK_THAT(err, Contains("loading_ramp_strain"));
}

TEST_CASE("cross-validated diagnosis: located and tested on what the fit to the others predicts") {
  // Rolling resistance concealed; the 200 kPa test held out: the friction
  // and modulus fitted to 50 and 100 kPa take up what they can of the hump
  // there, and their prediction of 200 kPa misses by what they cannot.
  const LabData lab = FakeRecordings(0.2, 0);
  DiagnosisOptions o = FakeOptions();
  o.hold_out = {"sigma3=200"};
  const DiagnosisProblem p = PrepareDiagnosis(lab, AtTruth(), o);
  REQUIRE(p.cross_validated());
  CHECK(p.held_tests == std::vector<bool>{false, false, true});
  FakeModel model;
  ResidualEvaluator ev(p, model);
  LocateResult l = Locate(p, ev, {});
  const Fingerprints fp = TakeFingerprints(p, l, ev, {});
  const LocateResult at_point = l;
  LocateHeldOut(p, fp.free_jacobian, &l);
  // Each held window's mean is the held rows' error after the weighted
  // least-squares fit of the free parameters to the other rows.
  const Eigen::VectorXd& w = l.noise.weight;
  const Eigen::MatrixXd Jw = w.asDiagonal() * fp.free_jacobian;
  const Eigen::VectorXd rw = l.base.r.cwiseProduct(w);
  const Eigen::Index nf = 2 * 31;
  const Eigen::VectorXd beta = Jw.topRows(nf).colPivHouseholderQr().solve(rw.head(nf));
  const Eigen::VectorXd predicted_error = l.base.r - fp.free_jacobian * beta;
  int held_windows = 0;
  for (size_t c = 0; c < l.windows.size(); ++c) {
    const LocatedWindow& lw = l.windows[c];
    CHECK(lw.held_out == (lw.sigma3_kpa == 200));
    if (!lw.held_out) {
      CHECK(lw.mean_residual_kpa == at_point.windows[c].mean_residual_kpa);
      continue;
    }
    ++held_windows;
    double mean = 0;
    for (int k : l.noise.cells[c].points) mean += predicted_error[k];
    mean /= l.noise.cells[c].points.size();
    CHECK(lw.mean_residual_kpa == Approx(mean).margin(1e-9 * (1 + std::fabs(mean))));
    CHECK(lw.noise_kpa > 0);
  }
  CHECK(held_windows >= 3);
  // The score test on the held rows names it, and recovers it.
  const std::vector<CandidateScore> ranking = ScoreCandidates(p, l, fp, l.base.r, {});
  REQUIRE(!ranking.empty());
  CHECK(ranking[0].effect == "rolling_resistance");
  CHECK(ranking[0].p_value < 1e-3);
  CHECK(std::fabs(ranking[0].estimate - 0.2) < 3 * ranking[0].estimate_se);
  for (const auto& e : ranking[0].explains) CHECK_THAT(e, Contains("sigma3 200 kPa"));
  // The whole diagnosis says what was fitted and what was held out.
  FakeModel model2;
  const DiagnosisSummary s = Diagnose(lab, AtTruth(), o, model2, {});
  CHECK(s.fitted_recordings ==
        std::vector<std::string>{"sigma3 50 kPa, 0 layer(s): q", "sigma3 100 kPa, 0 layer(s): q"});
  CHECK(s.held_out_recordings == std::vector<std::string>{"sigma3 200 kPa, 0 layer(s): q"});
  CHECK_THAT(s.plain_words, Contains("Cross-validated: the free parameters fitted to sigma3 50 "
                                     "kPa, 0 layer(s): q; sigma3 100 kPa") &&
                                Contains("(held out)"));
  REQUIRE(!s.verdict.empty());
  CHECK(s.verdict[0].name == "rolling_resistance");
  // Without an effect, nothing is significant on the held-out test.
  FakeModel model3;
  const DiagnosisSummary n = Diagnose(FakeRecordings(0, 0), AtTruth(), o, model3, {});
  for (const auto& c : n.ranking) CHECK(c.p_value > 0.01);
  CHECK(n.verdict.empty());
}

TEST_CASE("cross-validated diagnosis: a hold-out that selects nothing or everything is refused") {
  const LabData lab = FakeRecordings(0, 0);
  DiagnosisOptions o = FakeOptions();
  o.hold_out = {"sigma3=300"};
  CHECK_THROWS_WITH(
      PrepareDiagnosis(lab, AtTruth(), o),
      Contains("--hold-out sigma3=300 selects no recorded test") && Contains("50, 100, 200 kPa"));
  o.hold_out = {"layers=2"};
  CHECK_THROWS_WITH(PrepareDiagnosis(lab, AtTruth(), o), Contains("layer counts: 0"));
  o.hold_out = {"layers=0"};
  CHECK_THROWS_WITH(PrepareDiagnosis(lab, AtTruth(), o), Contains("holds out every recorded test"));
  o.hold_out = {"volumetric"};
  CHECK_THROWS_WITH(PrepareDiagnosis(lab, AtTruth(), o), Contains("with --no-volumetric"));
  o.use_volumetric = true;
  CHECK_THROWS_WITH(PrepareDiagnosis(lab, AtTruth(), o), Contains("no recorded test carries"));
  o.hold_out = {"sigma3=abc"};
  std::string err;
  CHECK(!o.IsValid(&err));
  CHECK_THAT(err, Contains("unknown hold-out 'sigma3=abc'") && Contains("volumetric"));
  // The calibration's side: the recordings without the held-out ones.
  const HeldOut h = ResolveHoldOut(lab, {"sigma3=100"});
  CHECK(DescribeHeldOut(lab, h) == "sigma3 100 kPa, 0 layer(s)");
  const LabData rest = WithoutHeldOut(lab, h);
  REQUIRE(rest.tests.size() == 2);
  CHECK(rest.tests[0].sigma3_kpa == 50);
  CHECK(rest.tests[1].sigma3_kpa == 200);
}

namespace {
// The fake's platen upturn at an effective strength response(mu_p).
class PlatenResponseModel : public FakeModel {
 public:
  explicit PlatenResponseModel(double (*response)(double)) : response_(response) {}
  double Q(const DemRequest& rq, double e) const override {
    return FakeQ(rq.sigma3_kpa, rq.params.clay.friction, rq.params.clay.effective_modulus, 0,
                 response_(EffectValue(rq.effects, "platen_friction")), rq.seed, e);
  }

 private:
  double (*response_)(double);
};
// Platen friction that acts only above 0.2 (then as the fake's upturn from
// there): its finite difference at the typical 0.3 is positive, its
// response at small values none.
double Threshold(double mu_p) { return std::max(0.0, mu_p - 0.2); }
// One whose upturn saturates at a small strength: its finite difference at
// the typical strength is a secant a tenth of its slope at zero, so a
// Gauss-Newton step from a point the free parameters do not fit overshoots.
double Saturating(double mu_p) { return 0.3 * std::tanh(mu_p / 0.03); }
}  // namespace

namespace {
// Recordings with the threshold platen friction's upturn at a strength
// `above` the threshold (0.2), on the fake model's curves; `mixed`: a
// downturn 1.5 times as large instead in the tests above 150 kPa (a
// shape no strength makes, nor helps with).
LabData ThresholdUpturn(double above, bool mixed = false) {
  LabData lab = FakeRecordings(0, 0);
  for (auto& t : lab.tests)
    for (size_t k = 0; k < t.axial_strain.size(); ++k) {
      const double x = t.axial_strain[k] / 0.15;
      const double sign = mixed && t.sigma3_kpa > 150 ? -1.5 : 1;
      t.deviator_stress_kpa[k] += sign * t.sigma3_kpa * 3.0 * above * x * x;
    }
  return lab;
}
DiagnosisOptions ThresholdOptions() {
  DiagnosisOptions o = FakeOptions();
  o.effects = {"platen_friction"};
  o.alpha = 0.49;
  o.min_signal_to_chaos = 0;
  o.max_effects = 1;
  o.next_tests.clear();
  return o;
}
}  // namespace

TEST_CASE(
    "diagnosis: a refit stuck at a threshold's neutral value, and the profile finds the fit") {
  // The recordings carry platen friction 0.22, 0.02 above its threshold;
  // its refit from the neutral value finds no response there and stays at
  // it (the null refit is then the same profile point: once a "two points
  // at the same value" error that stopped the DEM diagnosis). The profile
  // runs the whole range: the strengths under the threshold fit as well as
  // none (the others held, the score flat), and a second piece around the
  // truth fits too; the interval is their hull, and the profile's better
  // point is taken. Once the far piece was dropped as "where the response
  // turned", and the step said "not resolved" of an effect it could see.
  const DiagnosisOptions o = ThresholdOptions();
  PlatenResponseModel model(Threshold);
  const DiagnosisSummary s = Diagnose(ThresholdUpturn(0.02), AtTruth(), o, model, {});
  INFO(s.plain_words);
  REQUIRE(s.steps.size() == 1);
  const ModelStep& st = s.steps[0];
  INFO("refitted " << st.value << ", " << st.interval.method);
  CHECK(st.interval.method == "profile");
  CHECK(st.refit_by_profile);
  CHECK(st.value == Approx(0.22).margin(0.01));
  CHECK(st.interval.lo <= 0.22);
  CHECK(0.22 <= st.interval.hi);
  CHECK(st.kept);
  for (size_t i = 1; i < st.interval.profile.size(); ++i)
    CHECK(st.interval.profile[i].value > st.interval.profile[i - 1].value);
}

TEST_CASE("diagnosis: a refit that ends at the neutral value still gets its profile interval") {
  // The upturn where sigma3 <= 100 kPa, a downturn 1.5 times as large
  // where it is 200 kPa: a shape that no strength makes, nor helps with, so
  // the refit stays at the neutral value. The neutral value is consistent
  // and said so: once the others were only moved along the secant's
  // tangent, which misfit where nothing responds (z 2.3 at 0.05), and the
  // neutral value was excluded ("no value is consistent" before that, then
  // "between runs" around 0.2).
  DiagnosisOptions o = ThresholdOptions();
  const LabData lab = ThresholdUpturn(0.02, true);
  PlatenResponseModel model(Threshold);
  const DiagnosisSummary s = Diagnose(lab, AtTruth(), o, model, {});
  INFO(s.plain_words);
  REQUIRE(s.steps.size() == 1);
  const ModelStep& st = s.steps[0];
  INFO("refitted " << st.value << ", " << st.interval.method);
  CHECK(st.interval.method == "profile");
  CHECK(!st.interval.between_runs);
  CHECK(st.interval.open_below);
  CHECK(st.interval.lo == 0);
  CHECK(st.value == 0);
  CHECK_THAT(DescribeInterval(st), Contains("do not exclude its absence"));
  for (size_t i = 1; i < st.interval.profile.size(); ++i)
    CHECK(st.interval.profile[i].value > st.interval.profile[i - 1].value);
  CHECK(!st.kept);
  // Not kept, it is no explanation to separate from another.
  Explanation a, b;
  std::string why;
  CHECK(!ConfusablePair(s.steps, o.min_bic_drop, &a, &b, &why));
  ModelStep::Alternative other;
  other.effect = "rolling_resistance";
  std::vector<ModelStep> two = s.steps;
  two[0].alternatives = {other};  // at its neutral value too
  CHECK(!ConfusablePair(two, o.min_bic_drop, &a, &b, &why));
  // Not an explanation, but not excluded either: the reveal takes it up as
  // not resolved by these recordings, with the further tests that would
  // resolve it (the self-test's judgement then has a test to check).
  o.next_tests = DiagnosisOptions{}.next_tests;
  PlatenResponseModel again(Threshold);
  const DiagnosisSummary r = Diagnose(lab, AtTruth(), o, again, {});
  const RevealAdvice* rv = nullptr;
  for (const auto& x : r.reveal)
    if (x.effect == "platen_friction") rv = &x;
  REQUIRE(rv);
  CHECK(rv->unresolved);
  CHECK_THAT(rv->why, Contains("refitted, not kept") && Contains("do not exclude its absence"));
  CHECK_THAT(RevealWords(*rv), Contains("platen_friction is not resolved by these recordings"));
  CHECK(!rv->advice.rows.empty());
  CHECK_THAT(r.plain_words, Contains("is not resolved by these recordings"));
}

TEST_CASE("diagnosis: a calibration that had not converged is said, not called nothing missing") {
  // No effect in the recordings; the calibrated modulus 30% under the truth:
  // every window differs, the free parameters span the mismatch, so no
  // candidate is significant. The null refit removes it, and that is the
  // verdict.
  const LabData lab = FakeRecordings(0, 0);
  ModelParameters calibrated = AtTruth();
  calibrated.clay.effective_modulus *= 0.7;
  FakeModel model;
  const DiagnosisSummary s = Diagnose(lab, calibrated, FakeOptions(), model, {});
  INFO(s.plain_words);
  CHECK(s.verdict.empty());
  REQUIRE(s.unconverged.found);
  CHECK(s.unconverged.bic_after < s.unconverged.bic_before - 2);
  CHECK(s.bic_after == s.unconverged.bic_after);
  CHECK(s.params_after.clay.effective_modulus == Approx(kTrueModulus).epsilon(0.02));
  CHECK_THAT(s.plain_words, Contains("not its free parameters' optimum") &&
                                Contains("the mismatch was the calibration's"));
  CHECK_THAT(s.plain_words, !Contains("Nothing is missing"));
  // At the optimum: nothing to say about it.
  FakeModel model2;
  const DiagnosisSummary t = Diagnose(lab, AtTruth(), FakeOptions(), model2, {});
  CHECK(!t.unconverged.found);
  CHECK_THAT(t.plain_words, Contains("Nothing is missing"));
}

TEST_CASE("diagnosis: a contender is refitted from the null refit's end, never ending above it") {
  // An unconverged calibrated point (modulus 40% under) and a saturating
  // effect: refitted from the calibrated point, the contender ended at BIC
  // 44.2 against the null refit's 35.6 (the DEM user workflow's 58.5
  // against 46.2): a nested model fitting worse than the model it contains.
  DiagnosisOptions o = FakeOptions();
  o.effects = {"platen_friction"};
  const LabData lab = FakeRecordings(0, Saturating(0.02));
  ModelParameters calibrated = AtTruth();
  calibrated.clay.effective_modulus *= 0.6;
  PlatenResponseModel model(Saturating);
  const DiagnosisSummary s = Diagnose(lab, calibrated, o, model, {});
  INFO(s.plain_words);
  REQUIRE(!s.steps.empty());
  const ModelStep& st = s.steps.front();
  INFO("BIC start " << st.bic_before << ", null refit " << st.bic_null << ", with the contender "
                    << st.bic_after);
  CHECK(st.bic_null < st.bic_before - 2);
  // One more parameter costs ln(windows) at most.
  CHECK(st.bic_after <= st.bic_null + std::log(static_cast<double>(s.windows.size())) + 1e-6);
}

TEST_CASE(
    "diagnosis: from the null refit's end, steps of a quarter and a sixteenth find a "
    "saturating effect") {
  // A platen friction whose response saturates at a small strength
  // (0.3 tanh(mu / 0.03)), the calibrated modulus under the truth: the
  // refit from the calibrated point ends above the null refit, and from
  // the null refit's end the frozen Gauss-Newton step (a secant at the
  // typical 0.3) overshoots by tens of times. Probed at the step, a
  // quarter and a sixteenth of it in one batch, a lower point is found and
  // refitted from: kept, the truth inside its interval. Refitted from the
  // null end directly (before), it stayed at 0 in every case.
  // (truth 0.01 with the modulus at 0.8: the null refit alone fits it.)
  for (const auto& [truth, under] : {std::pair{0.01, 0.6}, {0.02, 0.6}, {0.02, 0.8}}) {
    DiagnosisOptions o = FakeOptions();
    o.effects = {"platen_friction"};
    const LabData lab = FakeRecordings(0, Saturating(truth));
    ModelParameters calibrated = AtTruth();
    calibrated.clay.effective_modulus *= under;
    calibrated.clay.friction *= 1.1;
    PlatenResponseModel model(Saturating);
    std::vector<std::string> log;
    const DiagnosisSummary s =
        Diagnose(lab, calibrated, o, model, [&log](const std::string& m) { log.push_back(m); });
    REQUIRE(!s.steps.empty());
    const ModelStep& st = s.steps.front();
    INFO("truth " << truth << ", modulus x" << under << ": " << st.value << " in " << st.interval.lo
                  << " .. " << st.interval.hi << "; " << s.plain_words);
    CHECK(std::any_of(log.begin(), log.end(), [](const std::string& m) {
      return m.find("a step from the null refit's end lowers the objective") != std::string::npos;
    }));
    CHECK(st.kept);
    CHECK(st.value > 0);
    CHECK(st.interval.lo <= truth);
    CHECK(truth <= st.interval.hi);
  }
}

TEST_CASE("diagnosis: the null refit is repeated from its end while it still lowers BIC") {
  // One frozen-Jacobian iteration per refit and a calibrated point far from
  // the optimum: one round leaves the calibration short, further rounds
  // finish it, and only then is "the mismatch was the calibration's" said
  // with the refit's parameters.
  const LabData lab = FakeRecordings(0, 0);
  ModelParameters calibrated = AtTruth();
  calibrated.clay.effective_modulus *= 0.4;
  calibrated.clay.friction += 0.05;
  DiagnosisOptions o = FakeOptions();
  o.ceres_iterations = 1;
  auto run = [&](int rounds, std::vector<std::string>* log) {
    DiagnosisOptions r = o;
    r.null_refit_rounds = rounds;
    FakeModel model;
    return Diagnose(lab, calibrated, r, model, [log](const std::string& m) { log->push_back(m); });
  };
  std::vector<std::string> log1, log3;
  const DiagnosisSummary one = run(1, &log1), three = run(3, &log3);
  INFO(three.plain_words);
  REQUIRE(three.unconverged.found);
  // The null refit's BIC after its rounds, as logged before the contenders.
  auto after_rounds = [](const std::vector<std::string>& l) {
    for (const auto& m : l)
      if (m.rfind("model: null refit BIC ", 0) == 0) return std::stod(m.substr(m.find("->") + 2));
    return HUGE_VAL;
  };
  const double bic_one = after_rounds(log1);
  INFO("null refit BIC after one round " << bic_one << ", after three " << after_rounds(log3));
  CHECK(after_rounds(log3) ==
        Approx(three.unconverged.bic_after).margin(0.05));  // logged to 3 digits
  CHECK(three.unconverged.bic_after < bic_one - 2);
  auto said = [](const std::vector<std::string>& l, const std::string& what) {
    return std::any_of(l.begin(), l.end(),
                       [&](const std::string& m) { return m.find(what) != std::string::npos; });
  };
  CHECK(said(log3, "null refit round 2"));
  CHECK(!said(log1, "null refit round 2"));
  CHECK(three.params_after.clay.effective_modulus == Approx(kTrueModulus).epsilon(0.05));
  // One round left it short, and a contender with its refit, probes and
  // profile then beat it (a platen friction of 0.0017 kept on recordings
  // without one, BIC -36.4 against 17): before it is kept, the null refit
  // is repeated from the contender's end (-44.6), and nothing is kept.
  INFO(one.plain_words);
  CHECK(said(log1, "refitted from platen_friction's end before it is kept"));
  CHECK(one.verdict.empty());
  REQUIRE(one.unconverged.found);
  CHECK(one.unconverged.bic_after < bic_one - 2);
  // Refused out of range.
  o.null_refit_rounds = 0;
  std::string error;
  CHECK(!o.IsValid(&error));
  CHECK_THAT(error, Contains("null_refit_rounds"));
}

TEST_CASE(
    "diagnosis: the interval of a free parameter or of an effect on in the params, asked for") {
  // Recordings with platen friction 0.2, the params file with it on at 0.2:
  // its interval holds 0.2 and excludes none, the friction's holds the truth.
  const LabData lab = FakeRecordings(0, 0.2);
  ModelParameters with = AtTruth();
  with.effects = {{"platen_friction", {{"friction", 0.2}}}};
  DiagnosisOptions o = FakeOptions();
  o.effects = {"rolling_resistance"};
  o.intervals = {"clay.friction", "effect.platen_friction.friction"};
  FakeModel model;
  const DiagnosisSummary s = Diagnose(lab, with, o, model, {});
  REQUIRE(s.intervals.size() == 2);
  for (const ParameterInterval& v : s.intervals) {
    INFO(v.parameter << ": " << DescribeInterval(v.interval, v.unit));
    CHECK(v.interval.method == "profile");
    CHECK(v.interval.lo <= v.value);
    CHECK(v.value <= v.interval.hi);
    CHECK(v.interval.profile.size() >= 5);
  }
  const ProfiledInterval &friction = s.intervals[0].interval, &platen = s.intervals[1].interval;
  CHECK(friction.lo <= kTrueFriction);
  CHECK(kTrueFriction <= friction.hi);
  CHECK(friction.hi - friction.lo < 0.1);  // the recordings determine it
  CHECK(platen.lo <= 0.2);
  CHECK(0.2 <= platen.hi);
  CHECK(!s.intervals[1].interval.open_below);  // no platen friction is excluded
  // Refused before any run, each saying what to do.
  auto refused = [&](const std::string& name) {
    DiagnosisOptions r = o;
    r.intervals = {name};
    try {
      PrepareDiagnosis(lab, with, r);
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  CHECK_THAT(refused("clay.bond_cohesion"),
             Contains("--interval clay.bond_cohesion: not a free parameter") &&
                 Contains("add it to --free"));
  CHECK_THAT(refused("effect.rolling_resistance.friction"),
             Contains("rolling_resistance is off in the params file") &&
                 Contains("--effects rolling_resistance"));
  CHECK_THAT(refused("effect.rolling.friction"), Contains("'rolling' is not an effect"));
  CHECK_THAT(refused("effect.platen_friction.mu"), Contains("has no parameter 'mu'"));
  CHECK_THAT(refused("clay.frction"), Contains("no parameter of that name"));
}

TEST_CASE("compensation: the held pass is taken when it finds an effect, or fits as well without") {
  DiagnosisSummary at, held;
  at.bic_after = 17.5;
  held.bic_after = 18.5;
  // An effect with plausible parameters: taken unless clearly worse.
  held.verdict = {{"rolling_resistance", {{"friction", 0.2}}}};
  CHECK(TakeHeldPass(at, held, 2));
  held.bic_after = 19.6;
  CHECK(!TakeHeldPass(at, held, 2));
  // No effect with plausible parameters against an effect at the
  // calibrated point: taken only when it fits at least as well.
  held.verdict.clear();
  at.verdict = {{"undrained_pore_pressure", {{"fluid_modulus_over_porosity", 2.5e6}}}};
  held.bic_after = 17.3;
  CHECK(TakeHeldPass(at, held, 2));
  held.bic_after = 17.6;
  CHECK(!TakeHeldPass(at, held, 2));
  // Nothing at either: nothing to replace.
  at.verdict.clear();
  held.bic_after = 10;
  CHECK(!TakeHeldPass(at, held, 2));
}

namespace {
// A rolling resistance the modulus stands in for along a curved valley: the
// effect stiffens the clay by exp(6 mu_r^2), and its own hump is weak. The
// modulus that compensates a strength mu_r falls as exp(-6 mu_r^2), so far
// from the refit it is off the refit's tangent.
class CurvedValleyModel : public FakeModel {
 public:
  double Q(const DemRequest& rq, double e) const override {
    return Curve(rq.sigma3_kpa, rq.params.clay.friction, rq.params.clay.effective_modulus,
                 EffectValue(rq.effects, "rolling_resistance"), rq.seed, e);
  }
  static double Curve(double s3, double mu, double modulus, double mu_r, uint64_t seed, double e) {
    return FakeQ(s3, mu, modulus * std::exp(6 * mu_r * mu_r), mu_r / 10, 0, seed, e);
  }
};

LabData CurvedValleyRecordings(double truth, unsigned noise_seed) {
  return RecordingsOf(
      [&](double s3, double e) {
        return CurvedValleyModel::Curve(s3, kTrueFriction, kTrueModulus, truth, 101, e);
      },
      noise_seed);
}

// The calibrated point that absorbed the valley's effect into the modulus,
// and the options of a model step on it (significant or not).
ModelParameters CurvedValleyCalibrated(double truth) {
  ModelParameters calibrated = AtTruth();
  calibrated.clay.effective_modulus = kTrueModulus * std::exp(6 * truth * truth);
  return calibrated;
}
DiagnosisOptions CurvedValleyOptions() {
  DiagnosisOptions o = FakeOptions();
  o.effects = {"rolling_resistance"};
  o.alpha = 0.2;  // a model step, significant or not
  return o;
}
}  // namespace

TEST_CASE("diagnosis: the profile refits the others where their first-order move fails") {
  // Truth mu_r 0.4; the calibration absorbed it into the modulus. The refit
  // ends near 0.22 and the profile's points above it, with the modulus on
  // the refit's tangent, misfit for the modulus' sake: the truth is
  // excluded. With the others refitted at the excluded points next to the
  // interval's ends it is inside, on every noise draw.
  const double truth = 0.4;
  int in_first_order = 0, in_one_refit = 0, in_refitted = 0, moved_by_profile = 0;
  for (unsigned noise_seed = 1; noise_seed <= 5; ++noise_seed) {
    const LabData lab = CurvedValleyRecordings(truth, noise_seed);
    const ModelParameters calibrated = CurvedValleyCalibrated(truth);
    DiagnosisOptions o = CurvedValleyOptions();
    for (const int refits : {0, 1, 3}) {
      o.profile_refits = refits;
      CurvedValleyModel model;
      const DiagnosisSummary s = Diagnose(lab, calibrated, o, model, {});
      REQUIRE(s.steps.size() == 1);
      const ProfiledInterval& v = s.steps[0].interval;
      INFO("noise " << noise_seed << ", refits " << refits << ": " << v.lo << " .. " << v.hi);
      REQUIRE(v.method == "profile");
      const bool in = v.lo <= truth && truth <= v.hi;
      // The estimate is the interval's centre: a refit that stopped short
      // of a point the profile's refits found lower is moved there.
      if (refits > 0) {
        CHECK(v.lo <= s.steps[0].value);
        CHECK(s.steps[0].value <= v.hi);
        moved_by_profile += s.steps[0].refit_by_profile;
      }
      if (refits == 0) {
        in_first_order += in;
        CHECK(v.refitted_points == 0);
      } else if (refits == 1) {
        in_one_refit += in;
      } else {
        in_refitted += in;
        CHECK(v.refitted_points > 0);
        CHECK(!v.unsettled_below);  // settled: the profile's own ends
        CHECK(!v.unsettled_above);
        CHECK(v.evaluations <= 7 + 4 * 2 * refits);  // two points, four candidates a batch
      }
    }
  }
  CHECK(in_first_order <= 1);
  CHECK(in_one_refit == 5);  // the ends' runs start from the refitted point
  CHECK(in_refitted == 5);
}

TEST_CASE("diagnosis: a profile end the refits leave still moving is widened, and said so") {
  // The same valley on a finer profile (8 points): the point above the
  // interval still loses 45% of its objective in its third batch of
  // refits. The interval is not shown to end there, so it is open above.
  const double truth = 0.4;
  const LabData lab = CurvedValleyRecordings(truth, 1);
  const ModelParameters calibrated = CurvedValleyCalibrated(truth);
  DiagnosisOptions o = CurvedValleyOptions();
  o.profile_points = 8;
  CurvedValleyModel model;
  const DiagnosisSummary s = Diagnose(lab, calibrated, o, model, {});
  REQUIRE(s.steps.size() == 1);
  const ProfiledInterval& v = s.steps[0].interval;
  INFO(DescribeInterval(s.steps[0]));
  CHECK(v.unsettled_above);
  CHECK(!v.unsettled_below);
  CHECK(v.open_above);
  CHECK(v.hi == Approx(1.0));  // the range's end
  CHECK(v.settled_hi < 0.6);   // the profile's own end
  CHECK(v.settled_lo == v.lo);
  CHECK(v.lo <= truth);
  CHECK_THAT(DescribeInterval(s.steps[0]),
             Contains("widened to the range's end above") && Contains("--profile-refits"));
  // Without refits nothing is widened (and the truth is outside: the test
  // above).
  o.profile_refits = 0;
  CurvedValleyModel model0;
  const DiagnosisSummary s0 = Diagnose(lab, calibrated, o, model0, {});
  REQUIRE(s0.steps.size() == 1);
  CHECK(!s0.steps[0].interval.unsettled_above);
  CHECK(s0.steps[0].interval.hi < truth);
}

namespace {
// The closed form plus a suction term: q gains response(s) kPa, ramped in
// over the first 2% of strain (a cohesion-like offset the same at every
// sigma3, which the friction and the modulus cannot mimic).
class SuctionModel : public FakeModel {
 public:
  explicit SuctionModel(double (*response)(double s)) : response_(response) {}
  double Curve(double s3, double mu, double modulus, double s, uint64_t seed, double e) const {
    return FakeQ(s3, mu, modulus, 0, 0, seed, e) + response_(s) * std::min(1.0, e / 0.02);
  }
  double Q(const DemRequest& rq, double e) const override {
    double s = 0;
    for (const auto& x : rq.effects)
      if (x.name == "suction_cohesion") s = x.values.at("suction");
    return Curve(rq.sigma3_kpa, rq.params.clay.friction, rq.params.clay.effective_modulus, s,
                 rq.seed, e);
  }
  // Recordings at suction `truth` on packing 101.
  LabData Recordings(double truth, unsigned noise_seed) const {
    return RecordingsOf(
        [&](double s3, double e) { return Curve(s3, kTrueFriction, kTrueModulus, truth, 101, e); },
        noise_seed);
  }

 private:
  double (*response_)(double s);
};

DiagnosisSummary DiagnoseSuction(SuctionModel& model, double truth, unsigned noise_seed) {
  DiagnosisOptions o = FakeOptions();
  o.effects = {"suction_cohesion"};
  return Diagnose(model.Recordings(truth, noise_seed), AtTruth(), o, model, {});
}
}  // namespace

TEST_CASE("diagnosis: an interval open at the top of the searched range reaches the bound") {
  // Suction whose response saturates (a meniscus force that has reached
  // its full value by ~100 kPa): the truth 300 kPa lies above the model
  // step's range (typical 20 kPa / free_step 0.1 = 200 kPa), where every
  // strength fits as well as the truth. Reporting the interval up to the
  // searched 200 kPa would exclude it; the strengths above were not run,
  // so the interval reaches the effect's bound.
  const double truth = 3e5;
  SuctionModel model([](double s) { return 6.0 * (1 - std::exp(-s / 3e4)); });
  const DiagnosisSummary s = DiagnoseSuction(model, truth, 3);
  REQUIRE(s.steps.size() == 1);
  const ModelStep& st = s.steps[0];
  const ProfiledInterval& v = st.interval;
  INFO(DescribeInterval(st));
  REQUIRE(v.method == "profile");
  CHECK(!v.open_below);  // its absence is excluded
  CHECK(v.open_above);
  CHECK(v.searched_hi == Approx(2e5));
  CHECK(v.searched_hi < truth);  // the searched range alone would exclude the truth
  CHECK(v.hi == 1e6);            // the effect's bound
  CHECK(v.lo <= truth);
  CHECK(truth <= v.hi);
  CHECK_THAT(DescribeInterval(st), Contains("profiled range (to 2e+05 Pa)") &&
                                       Contains("up to its bound 1e+06 Pa, were not run"));
}

TEST_CASE("diagnosis: a refit that ends at the top of the effect's range widens it") {
  // A suction whose response keeps growing (2 kPa per 100 kPa): the truth
  // 300 kPa lies above the model step's 200 kPa range (typical 20 kPa /
  // free_step 0.1). The refit ends at the range's top; widened towards
  // the effect's bound (1 MPa), it finds the truth.
  const double truth = 3e5;
  SuctionModel model([](double s) { return 2.0 * s / 1e5; });
  const DiagnosisSummary s = DiagnoseSuction(model, truth, 5);
  REQUIRE(s.steps.size() == 1);
  const ModelStep& st = s.steps[0];
  INFO(DescribeInterval(st));
  CHECK(st.kept);
  CHECK(st.value == Approx(truth).epsilon(0.1));
  CHECK(st.interval.searched_hi > 2e5);  // widened
  CHECK(st.interval.searched_hi <= 1e6);
  CHECK(st.interval.lo <= truth);
  CHECK(truth <= st.interval.hi);
  CHECK(!st.interval.open_above);
  REQUIRE(s.verdict.size() == 1);
  CHECK(s.verdict[0].name == "suction_cohesion");
}

TEST_CASE("diagnosis: a refit stopped short is moved to the profile's better point") {
  // The curved valley with one Ceres iteration and no polish: the refit
  // stops short of the valley's floor; the profile's refits then reach
  // points below it. The step's estimate, curves and BIC are moved there,
  // so the estimate is inside its own interval, the centre of it.
  const double truth = 0.4;
  int moved = 0;
  for (unsigned noise_seed = 1; noise_seed <= 5; ++noise_seed) {
    const LabData lab = CurvedValleyRecordings(truth, noise_seed);
    const ModelParameters calibrated = CurvedValleyCalibrated(truth);
    DiagnosisOptions o = CurvedValleyOptions();
    o.ceres_iterations = 1;
    o.polish_iterations = 0;
    CurvedValleyModel model;
    const DiagnosisSummary s = Diagnose(lab, calibrated, o, model, {});
    REQUIRE(s.steps.size() == 1);
    const ModelStep& st = s.steps[0];
    INFO("noise " << noise_seed << ": " << st.value << " in " << st.interval.lo << " .. "
                  << st.interval.hi << (st.refit_by_profile ? " (moved)" : ""));
    REQUIRE(st.interval.method == "profile");
    CHECK(st.interval.lo <= st.value);
    CHECK(st.value <= st.interval.hi);
    moved += st.refit_by_profile;
  }
  CHECK(moved > 0);
}

TEST_CASE("diagnosis: a profile whose lowest point is rejected runs at the score's zero") {
  // The curved valley, the refit stopped at the neutral value (one Ceres
  // iteration): the others moved along the refit's tangent misfit away from
  // it, so the objective's lowest run is the refit's, rejected by the score
  // (six points: z -3.1 there, -1.6 and 0.6 at the next two). The estimate
  // is the score's zero between them and the step is moved inside its
  // interval, which holds the truth 0.4; "no value is consistent" before,
  // on every noise draw.
  // Two points and no refits of the others: no run falls inside the
  // interval but the one made at its estimate (without it the step stays
  // at 0, outside, on four draws of five).
  const double truth = 0.4;
  for (const int points : {6, 2}) {
    for (unsigned noise_seed = 1; noise_seed <= 5; ++noise_seed) {
      const LabData lab = CurvedValleyRecordings(truth, noise_seed);
      DiagnosisOptions o = CurvedValleyOptions();
      o.ceres_iterations = 1;
      o.polish_iterations = 0;
      o.profile_points = points;
      if (points == 2) o.profile_refits = 0;
      CurvedValleyModel model;
      const DiagnosisSummary s = Diagnose(lab, CurvedValleyCalibrated(truth), o, model, {});
      REQUIRE(s.steps.size() == 1);
      const ModelStep& st = s.steps[0];
      INFO(points << " points, noise " << noise_seed << ": " << st.value << " in " << st.interval.lo
                  << " .. " << st.interval.hi << ": " << st.interval.method);
      REQUIRE(st.interval.method == "profile");
      CHECK(st.interval.lo <= st.value);
      CHECK(st.value <= st.interval.hi);
      CHECK(st.refit_by_profile);
      CHECK(st.interval.lo <= truth);
      CHECK(truth <= st.interval.hi);
      if (points == 2) {
        // The two, then at the estimate and the bracket's quarters, each
        // with the others moved and held: a run the score accepts inside.
        INFO("profile runs " << st.interval.evaluations);
        CHECK(st.interval.evaluations <= 2 * (2 + 4 * 3));
        CHECK(
            std::any_of(st.interval.profile.begin(), st.interval.profile.end(), [&](const auto& p) {
              return p.value >= st.interval.lo && p.value <= st.interval.hi &&
                     std::fabs(p.z) <= 1.96;  // t >= 1.96
            }));
      }
    }
  }
}

TEST_CASE("diagnosis: a saturating response past its rise gets an interval that holds the truth") {
  // Platen friction 0.3 tanh(mu / 0.03), the truth 0.05 (the response at
  // 93% of its plateau), the calibrated modulus 40-100% of the truth and
  // the friction 10% over; 25 noise draws each. The coarse profile's first
  // point above 0 is on the plateau. Once the truth was inside 5 of 12
  // intervals: the others moved along the secant's tangent misfit on the
  // plateau (z 1.6 at 0.27, 6.4 at 0.4 where nothing responds), and the
  // zero interpolated across the 0 - 0.27 gap, where z is far from linear,
  // moved a few per cent a pass. With the others also held (the lower
  // objective taken), the bracket's quarters run, and an end interpolated
  // across a gap wider than a quarter of the interval run too: the truth
  // inside at the 95% level, and the plateau excluded (the recordings
  // resolve the last 7% of the response).
  int inside = 0, informative = 0, estimate_inside = 0, kept = 0, cases = 0;
  double runs = 0;
  for (const double under : {0.4, 0.6, 0.8, 1.0})
    for (unsigned noise_seed = 1; noise_seed <= 25; ++noise_seed) {
      DiagnosisOptions o = FakeOptions();
      o.effects = {"platen_friction"};
      const double truth = 0.05;
      const LabData lab = RecordingsOf(
          [&](double s3, double e) {
            return FakeQ(s3, kTrueFriction, kTrueModulus, 0, Saturating(truth), 101, e);
          },
          noise_seed);
      ModelParameters calibrated = AtTruth();
      calibrated.clay.effective_modulus *= under;
      calibrated.clay.friction *= 1.1;
      PlatenResponseModel model(Saturating);
      const DiagnosisSummary s = Diagnose(lab, calibrated, o, model, {});
      REQUIRE(!s.steps.empty());
      const ModelStep& st = s.steps.front();
      const ProfiledInterval& v = st.interval;
      INFO("modulus x" << under << ", noise " << noise_seed << ": " << st.value << " in " << v.lo
                       << " .. " << v.hi);
      REQUIRE(v.method == "profile");
      ++cases;
      inside += v.lo <= truth && truth <= v.hi;
      informative += v.lo > 0.03 && v.hi < 0.1;
      estimate_inside += v.lo <= st.value && st.value <= v.hi;
      kept += st.kept;
      runs += v.evaluations;
    }
  INFO("truth inside " << inside << ", informative " << informative << ", kept " << kept << " of "
                       << cases << "; " << runs / cases << " profile runs each");
  CHECK(inside >= 90);  // 95 expected of 100; fewer than 90 has probability 1.1%
  CHECK(informative >= 90);
  CHECK(estimate_inside == cases);
  CHECK(kept == cases);
  CHECK(runs / cases <= 40);
}
