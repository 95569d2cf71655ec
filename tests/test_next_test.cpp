// The next-test advice (calibrate/diagnosis/next_test.h) on a closed-form
// model where two effects are the same on q (rolling resistance and platen
// friction add the same hump) and only rolling resistance changes the
// volume: the menu must put recording the volume change first, the tests
// that record q alone near zero, and recording the volume change must then
// separate the two (BIC gap >= 6) where q alone did not.
#include <algorithm>
#include <catch2/catch.hpp>
#include <cmath>
#include <random>

#include "calibrate/diagnosis/diagnosis.h"
#include "calibrate/diagnosis/next_test.h"
#include "fake_model.h"
#include "runs/files/diagnosis_report.h"
#include "runs/jobs/diagnosis_selftest.h"
#include "test_files.h"

using namespace demcal;
using namespace demcal::fake;
using Catch::Matchers::Contains;
using demcal::testing::Fresh;
using demcal::testing::Slurp;
namespace fs = std::filesystem;

namespace {

class ConfusableModel : public FakeModel {
 public:
  double Q(const DemRequest& rq, double e) const override {
    return Curve(rq.sigma3_kpa, rq.params.clay.friction, rq.params.clay.effective_modulus,
                 EffectValue(rq.effects, "rolling_resistance"),
                 EffectValue(rq.effects, "platen_friction"), rq.seed, e);
  }
  double V(const DemRequest& rq, double e) const override {
    return Volume(rq.sigma3_kpa, rq.params.clay.friction,
                  EffectValue(rq.effects, "rolling_resistance"), rq.seed, e);
  }
  // Both effects add the fake's rolling hump, in their sum.
  static double Curve(double s3, double mu, double modulus, double mu_r, double mu_p, uint64_t seed,
                      double e) {
    return FakeQ(s3, mu, modulus, mu_r + mu_p, 0, seed, e);
  }
  // Compression then dilation; more friction and rolling resistance dilate
  // more; a packing share of ~1e-4.
  static double Volume(double s3, double mu, double mu_r, uint64_t seed, double e) {
    return 0.004 * (1 - std::exp(-e / 0.01)) - 0.03 * mu * e - 0.08 * mu_r * e +
           0.02 * PackingNoise(s3, seed + 1000, e) / s3;
  }
};

// Truth: the fake's friction and modulus with a rolling resistance of 0.1,
// recorded on packing 101 (q with 0.3 kPa of white noise; the volume change
// with 2e-5 when `volume`).
LabData Recordings(bool volume) {
  LabData lab = FakeRecordings(0, 0);
  std::mt19937 rng(11);
  std::normal_distribution<double> nq(0, 0.3), nv(0, 2e-5);
  for (auto& t : lab.tests) {
    t.volumetric_strain.clear();
    for (size_t k = 0; k < t.axial_strain.size(); ++k) {
      const double e = t.axial_strain[k];
      t.deviator_stress_kpa[k] =
          ConfusableModel::Curve(t.sigma3_kpa, kTrueFriction, kTrueModulus, 0.1, 0, 101, e) +
          nq(rng);
      if (volume)
        t.volumetric_strain.push_back(
            ConfusableModel::Volume(t.sigma3_kpa, kTrueFriction, 0.1, 101, e) + nv(rng));
    }
  }
  return lab;
}

DiagnosisOptions Options() {
  DiagnosisOptions o;
  o.free = {"clay.friction", "clay.effective_modulus"};
  o.effects = {"rolling_resistance", "platen_friction"};
  o.refit_candidates = 2;  // both contenders refitted: their BIC is what ties
  o.max_effects = 1;
  return o;
}

const NextTestRow* Row(const NextTestAdvice& a, const std::string& kind) {
  for (const auto& r : a.rows)
    if (r.test.kind == kind) return &r;
  return nullptr;
}

}  // namespace

TEST_CASE("next test: the volume change separates two effects that q alone cannot") {
  ConfusableModel model;
  const LabData q_only = Recordings(false);
  const DiagnosisSummary s = Diagnose(q_only, AtTruth(), Options(), model, {});
  INFO(s.plain_words);
  REQUIRE(s.steps.size() == 1);
  REQUIRE(s.steps[0].alternatives.size() == 1);
  const double gap_q = std::fabs(s.steps[0].alternatives[0].bic_after - s.steps[0].bic_after);
  CHECK(gap_q < 2);  // the two are not separated by q
  REQUIRE(s.next_test.size() == 1);
  const NextTestAdvice& adv = s.next_test.front();
  CHECK(((adv.a == "rolling_resistance" && adv.b == "platen_friction") ||
         (adv.a == "platen_friction" && adv.b == "rolling_resistance")));
  CHECK_THAT(adv.why, Contains("BIC differ by"));
  // Every kind asked for is on the menu (reinforced: none recorded), and
  // the two the kernel cannot do are said.
  REQUIRE(adv.rows.size() == 5);
  for (const auto& r : adv.rows) CHECK(r.ok);
  CHECK(adv.rows.front().test.kind == "volume_change");
  CHECK(adv.rows.front().windows == 12);  // four windows of each test's volume change
  // The difference is 0.08 x 0.1 x strain of dilation against ~1e-4 of
  // packing noise: many s.d.; the friction could take up part of it only by
  // spoiling q.
  CHECK(adv.rows.front().separation > 10);
  CHECK(adv.rows.front().separation <= adv.rows.front().separation_before_refit + 1e-9);
  // q alone at another sigma3 or with a grid: the same for both effects
  // (the model ignores layers).
  for (const char* k : {"sigma3", "reinforced"}) {
    const NextTestRow* r = Row(adv, k);
    REQUIRE(r);
    CHECK(r->separation < 1);
  }
  CHECK(std::count_if(adv.not_offered.begin(), adv.not_offered.end(),
                      [](const std::string& m) { return m.rfind("unload_reload:", 0) == 0; }) == 1);
  CHECK_THAT(s.plain_words, Contains("record the volume change of the tests at 50 kPa, 100 kPa "
                                     "and 200 kPa: expected separation"));
  // Do what it says: with the volume change recorded, the refits are apart.
  ConfusableModel model2;
  const DiagnosisSummary v = Diagnose(Recordings(true), AtTruth(), Options(), model2, {});
  INFO(v.plain_words);
  REQUIRE(v.steps.size() == 1);
  CHECK(v.steps[0].effect == "rolling_resistance");
  CHECK(v.steps[0].kept);
  // Platen friction is either refitted and 6 or more BIC worse, or (as
  // here) no longer a contender (its estimate from the volume change's
  // residual is below neutral): the score test itself tells them apart.
  const CandidateScore* platen = nullptr;
  for (const auto& c : v.ranking)
    if (c.effect == "platen_friction") platen = &c;
  REQUIRE(platen);
  INFO("platen friction's p " << platen->p_value << ", estimate " << platen->estimate);
  if (v.steps[0].alternatives.empty())
    CHECK(!(platen->admissible && platen->p_value < Options().alpha));
  else
    CHECK(v.steps[0].alternatives[0].bic_after - v.steps[0].bic_after >= 6);
  // Now separated: no advice, and none offered for the volume change.
  CHECK(v.next_test.empty());
}

TEST_CASE("next test: the menu follows the recordings, and a kind not on it is refused") {
  DiagnosisOptions o = Options();
  std::vector<std::string> refused;
  const auto plain = NextTestMenu(Recordings(false), o, &refused);
  REQUIRE(plain.size() == 5);
  CHECK(plain[0].tests.size() == 3);
  CHECK(plain[1].tests[0].first == 10);   // a fifth of the lowest sigma3
  CHECK(plain[2].tests[0].first == 25);   // half the lowest
  CHECK(plain[3].tests[0].first == 400);  // twice the highest
  CHECK(!plain[2].volumetric);            // recorded as the others are: q only
  CHECK(plain[4].tests[0] == std::pair<double, int>(100, 3));
  refused.clear();
  const auto with_volume = NextTestMenu(Recordings(true), o, &refused);
  CHECK(with_volume.size() == 4);  // the volume change is recorded
  CHECK(with_volume[0].volumetric);
  CHECK(std::find(refused.begin(), refused.end(),
                  "volume_change: every recorded test has its volume change") != refused.end());
  o.next_tests = {"sigma3"};
  CHECK(NextTestMenu(Recordings(false), o, nullptr).size() == 3);
  o.next_tests = {"unload"};
  std::string err;
  CHECK(!o.IsValid(&err));
  CHECK_THAT(err, Contains("unknown next test 'unload'") && Contains("volume_change"));
  ConfusableModel model;
  CHECK_THROWS_WITH(Diagnose(Recordings(false), AtTruth(), o, model, {}),
                    Contains("unknown next test"));
  // No menu: no advice and no runs for it.
  o.next_tests = {};
  ConfusableModel quiet;
  const DiagnosisSummary s = Diagnose(Recordings(false), AtTruth(), o, quiet, {});
  CHECK(s.next_test.empty());
}

TEST_CASE("next test: the advice is read back, and following it needs the advised recording") {
  ConfusableModel model;
  const LabData q_only = Recordings(false);
  const DiagnosisSummary s = Diagnose(q_only, AtTruth(), Options(), model, {});
  REQUIRE(s.next_test.size() == 1);
  const NextTestAdvice& adv = s.next_test.front();
  const fs::path dir = Fresh("next_test_follow");
  WriteDiagnosisReport(q_only, Options(), s, dir.string(), false);
  const NextTestAdvice r = ReadNextTestAdvice((dir / "diagnosis.json").string());
  CHECK(r.a == adv.a);
  CHECK(r.b == adv.b);
  CHECK(r.bic_a == adv.bic_a);
  CHECK(r.bic_b == adv.bic_b);
  REQUIRE(r.rows.size() == adv.rows.size());
  CHECK(r.rows[0].test.tests == adv.rows[0].test.tests);
  CHECK(r.rows[0].test.volumetric);
  CHECK(!r.rows[0].test.q);
  CHECK(r.rows[0].separation == Approx(adv.rows[0].separation));
  CHECK_THAT(Slurp(dir / "report.md"), Contains("## The next test to run"));
  // Recordings without what the advice needs are refused, naming it.
  CHECK_THAT(MissingForAdvisedTest(q_only, r.rows[0].test),
             Contains("with its volume change") && Contains("volumetric_strain column"));
  CHECK(MissingForAdvisedTest(Recordings(true), r.rows[0].test).empty());
  const NextTestRow* high = nullptr;
  for (const auto& row : r.rows)
    if (row.test.kind == "sigma3" && row.test.tests[0].first == 400) high = &row;
  REQUIRE(high);
  CHECK_THAT(MissingForAdvisedTest(q_only, high->test),
             Contains("sigma3 = 400 kPa") && Contains("do not have: add it"));
  // Followed: the pair alone, both offered for a refit; platen friction's
  // estimate from the volume change is below neutral, so the data reject it.
  const DiagnosisOptions fo = FollowAdviceOptions(Options(), r.a, r.b);
  CHECK(fo.effects.size() == 2);
  CHECK(fo.next_tests.empty());
  ConfusableModel model2;
  const DiagnosisSummary f = Diagnose(Recordings(true), AtTruth(), fo, model2, {});
  std::string why;
  const double gap = PairBicGap(f, "rolling_resistance", "platen_friction", &why);
  INFO(why);
  if (std::isnan(gap))
    CHECK_THAT(why, Contains("platen_friction is not admissible"));
  else
    CHECK(gap >= 6);
  // On the command line, before any run.
  {
    std::ofstream csv(dir / "q_only.csv");
    csv << "sigma3_kPa,layers,axial_strain,deviator_stress_kPa\n";
    for (const auto& t : q_only.tests)
      for (size_t k = 0; k < t.axial_strain.size(); ++k)
        csv << t.sigma3_kpa << "," << t.layers << "," << t.axial_strain[k] << ","
            << t.deviator_stress_kpa[k] << "\n";
  }
  std::ofstream(dir / "p.toml") << "[clay]\nfriction = 0.35\n";
  const int rc = demcal::testing::Shell(
      std::string(DEMCAL_BINARY) + " diagnose --quiet --lab " + (dir / "q_only.csv").string() +
      " --params " + (dir / "p.toml").string() + " --follow " + (dir / "diagnosis.json").string() +
      " --out " + (dir / "o").string() + " > " + (dir / "log").string() + " 2>&1");
  CHECK(rc != 0);
  CHECK_THAT(Slurp(dir / "log"),
             Contains("diagnose --follow") && Contains("volumetric_strain column"));
  CHECK(!fs::exists(dir / "o" / "journal.csv"));
  // Files without advice.
  std::ofstream(dir / "none.json") << "{\"next_test\": null}\n";
  CHECK_THROWS_WITH(ReadNextTestAdvice((dir / "none.json").string()),
                    Contains("has no next-test advice"));
  CHECK_THROWS_WITH(ReadNextTestAdvice((dir / "missing.json").string()), Contains("cannot read"));
}

namespace {
// Rolling resistance acts on q exactly as twice its value of friction (the
// free parameters mimic it), but compacts where friction dilates.
class MimicRollingModel : public FakeModel {
 public:
  double Q(const DemRequest& rq, double e) const override {
    return FakeQ(rq.sigma3_kpa, rq.params.clay.friction + 2 * Mu(rq),
                 rq.params.clay.effective_modulus, 0, EffectValue(rq.effects, "platen_friction"),
                 rq.seed, e);
  }
  double V(const DemRequest& rq, double e) const override {
    return Volume(rq.sigma3_kpa, rq.params.clay.friction, Mu(rq), rq.seed, e);
  }
  static double Mu(const DemRequest& rq) { return EffectValue(rq.effects, "rolling_resistance"); }
  static double Volume(double s3, double mu, double mu_r, uint64_t seed, double e) {
    return 0.004 * (1 - std::exp(-e / 0.01)) - 0.03 * mu * e + 0.05 * mu_r * e +
           0.02 * PackingNoise(s3, seed + 1000, e) / s3;
  }
};
}  // namespace

TEST_CASE("reveal: what the free parameters mimic on q, the volume change shows, from its limit") {
  MimicRollingModel model;
  const LabData q_only = FakeRecordings(0, 0);
  DiagnosisOptions o = Options();
  const DiagnosisSummary s = Diagnose(q_only, AtTruth(), o, model, {});
  INFO(s.plain_words);
  const RevealAdvice* rolling = nullptr;
  for (const auto& r : s.reveal)
    if (r.effect == "rolling_resistance") rolling = &r;
  REQUIRE(rolling);
  CHECK_THAT(rolling->why, Contains("free parameters reproduce"));
  for (const auto& r : s.reveal) CHECK(r.effect != "platen_friction");  // observable on q
  const NextTestRow* volume = Row(rolling->advice, "volume_change");
  REQUIRE(volume);
  REQUIRE(volume->ok);
  INFO("volume change: separation " << volume->separation << ", limit " << volume->detection_limit);
  CHECK(volume->detection_limit < rolling->upper);
  CHECK(volume->detection_limit > 0);
  // On q alone at another sigma3 it stays mimicked: no strength in range.
  const NextTestRow* s3 = Row(rolling->advice, "sigma3");
  REQUIRE(s3);
  CHECK(!(s3->detection_limit <= rolling->upper));
  CHECK_THAT(s.plain_words, Contains("rolling_resistance is not observable in these recordings") &&
                                Contains("to see it, record the volume change"));
  // The limit is what it says: with the volume change recorded and rolling
  // resistance at twice the limit, the score test finds it; at none, not.
  auto with_volume = [&](double mu_r) {
    LabData lab = FakeRecordings(0, 0);
    std::mt19937 rng(5);
    std::normal_distribution<double> nq(0, 0.3), nv(0, 2e-5);
    for (auto& t : lab.tests)
      for (size_t k = 0; k < t.axial_strain.size(); ++k) {
        const double e = t.axial_strain[k];
        t.deviator_stress_kpa[k] =
            FakeQ(t.sigma3_kpa, kTrueFriction + 2 * mu_r, kTrueModulus, 0, 0, 101, e) + nq(rng);
        t.volumetric_strain.push_back(
            MimicRollingModel::Volume(t.sigma3_kpa, kTrueFriction, mu_r, 101, e) + nv(rng));
      }
    return lab;
  };
  o.max_effects = 0;  // the score test only
  o.next_tests.clear();
  const double limit = volume->detection_limit;
  for (double mu_r : {0.0, 2 * limit}) {
    MimicRollingModel m;
    const DiagnosisSummary v = Diagnose(with_volume(mu_r), AtTruth(), o, m, {});
    const CandidateScore* c = nullptr;
    for (const auto& r : v.ranking)
      if (r.effect == "rolling_resistance") c = &r;
    REQUIRE(c);
    INFO("rolling resistance " << mu_r << ": p " << c->p_value << ", estimate " << c->estimate);
    CHECK((c->p_value < o.alpha) == (mu_r > 0));
  }
}

TEST_CASE("reveal: an effect seen only above its typical strength is said to go unseen there") {
  // Platen friction at a hundredth of the fake's response: observable, but
  // its detection limit is above its typical value.
  class WeakPlatenModel : public FakeModel {
   public:
    double Q(const DemRequest& rq, double e) const override {
      return FakeQ(rq.sigma3_kpa, rq.params.clay.friction, rq.params.clay.effective_modulus,
                   EffectValue(rq.effects, "rolling_resistance"),
                   0.01 * EffectValue(rq.effects, "platen_friction"), rq.seed, e);
    }
  } model;
  const DiagnosisSummary s = Diagnose(FakeRecordings(0, 0), AtTruth(), Options(), model, {});
  const CandidateScore* platen = nullptr;
  for (const auto& c : s.ranking)
    if (c.effect == "platen_friction") platen = &c;
  REQUIRE(platen);
  REQUIRE(platen->observable);
  INFO("platen friction's limit " << platen->detection_limit);
  CHECK(platen->detection_limit > 0.3);  // its typical value
  const RevealAdvice* r = nullptr;
  for (const auto& x : s.reveal)
    if (x.effect == "platen_friction") r = &x;
  REQUIRE(r);
  CHECK(r->observable);
  CHECK_THAT(RevealWords(*r), Contains("platen_friction at a typical strength would go unseen") &&
                                  Contains("above its typical value 0.3"));
  // Rolling resistance is seen at its typical strength: not in the list.
  for (const auto& x : s.reveal) CHECK(x.effect != "rolling_resistance");
}

TEST_CASE("self-test judgement: named right inside the interval, or said unseen with its test") {
  // A case with rolling resistance 0.3 concealed, judged on hand-made
  // diagnoses.
  auto judge = [](const DiagnosisSummary& ds) {
    SelftestCase c;
    c.concealed = "rolling_resistance";
    c.truth_value = 0.3;
    JudgeSelftestCase(ds, &c);
    return c;
  };
  DiagnosisSummary none;  // nothing named, nothing said
  CHECK(!judge(none).passed_issue30);
  // Said unseen, with a test that detects it below the truth: passes, with
  // the best such test.
  DiagnosisSummary said;
  RevealAdvice r;
  r.effect = "rolling_resistance";
  NextTestRow a, b, weak;
  a.test.words = "record the volume change";
  a.detection_limit = 0.06;
  b.test.words = "run a test at sigma3 = 400 kPa";
  b.detection_limit = 0.12;
  weak.test.words = "run a test with 3 geogrid layers";
  weak.detection_limit = 0.4;  // above the truth: would not show it
  r.advice.rows = {b, weak, a};
  said.reveal = {r};
  SelftestCase c = judge(said);
  CHECK(c.reported_unseen);
  CHECK(c.reported_test == "record the volume change");
  CHECK(c.reported_limit == 0.06);
  CHECK(c.passed_issue30);
  // Only a test that would not show it at the concealed strength: no pass.
  r.advice.rows = {weak};
  said.reveal = {r};
  CHECK(!judge(said).passed_issue30);
  // Named right: the truth must be inside the profile's interval.
  DiagnosisSummary named;
  named.verdict = {{"rolling_resistance", {{"friction", 0.25}}}};
  ModelStep st;
  st.effect = "rolling_resistance";
  st.kept = true;
  st.interval.method = "profile";
  st.interval.lo = 0.2;
  st.interval.hi = 0.35;
  named.steps = {st};
  CHECK(judge(named).passed_issue30);
  named.steps[0].interval.hi = 0.28;
  CHECK(!judge(named).passed_issue30);
  // Another effect named, even with rolling resistance said unseen: no pass.
  DiagnosisSummary wrong = said;
  r.advice.rows = {a};
  wrong.reveal = {r};
  wrong.verdict = {{"undrained_pore_pressure", {{"fluid_modulus_over_porosity", 2e6}}}};
  CHECK(!judge(wrong).passed_issue30);
  // Without a concealed effect: passes when nothing is named.
  SelftestCase n;
  JudgeSelftestCase(none, &n);
  CHECK(n.passed_issue30);
  JudgeSelftestCase(wrong, &n);
  CHECK(!n.passed_issue30);
}

TEST_CASE("self-test detection-limit check: detected at or above the limit, not below") {
  // Rolling resistance concealed, its score at the calibrated point
  // hand-made: the check compares significance at alpha with the limit.
  DiagnosisSummary ds;
  CandidateScore other, own;
  other.effect = "platen_friction";
  other.p_value = 1e-6;  // another effect's score is not the concealed one's
  own.effect = "rolling_resistance";
  own.detection_limit = 0.05;
  ds.ranking = {other, own};
  auto check = [&](double truth, double p) {
    SelftestCase c;
    c.concealed = "rolling_resistance";
    c.truth_value = truth;
    ds.ranking[1].p_value = p;
    JudgeDetectionLimit(ds, 0.01, &c);
    REQUIRE(c.limit_checked);
    CHECK(c.concealed_limit == ds.ranking[1].detection_limit);
    return c;
  };
  SelftestCase c = check(0.1, 0.001);  // above, detected
  CHECK(c.concealed_detected);
  CHECK(c.limit_agrees);
  c = check(0.02, 0.3);  // below, not detected
  CHECK(!c.concealed_detected);
  CHECK(c.limit_agrees);
  c = check(0.02, 0.001);  // below, yet detected: the limit was too high
  CHECK(!c.limit_agrees);
  c = check(0.1, 0.02);  // above, not significant at 0.01: the limit was too low
  CHECK(!c.concealed_detected);
  CHECK(!c.limit_agrees);
  // Significant with the wrong sign is not a detection.
  ds.ranking[1].admissible = false;
  c = check(0.1, 0.001);
  CHECK(!c.concealed_detected);
  ds.ranking[1].admissible = true;
  // Not observable (infinite limit): agrees only when not detected.
  ds.ranking[1].detection_limit = HUGE_VAL;
  CHECK(check(0.1, 0.3).limit_agrees);
  CHECK(!check(0.1, 0.001).limit_agrees);
  // Not a candidate, or no effect concealed: not checked.
  SelftestCase none;
  JudgeDetectionLimit(ds, 0.01, &none);
  CHECK(!none.limit_checked);
  SelftestCase absent;
  absent.concealed = "membrane_restraint";
  JudgeDetectionLimit(ds, 0.01, &absent);
  CHECK(!absent.limit_checked);
}

TEST_CASE("what the curves cannot show is said with how to measure it directly") {
  // The registry: apparatus and moisture effects have a direct measurement,
  // particle-scale parameters none.
  REQUIRE(FindEffect("membrane_restraint"));
  CHECK_THAT(FindEffect("membrane_restraint")->direct_measurement, Contains("strip"));
  CHECK(!FindEffect("platen_friction")->direct_measurement.empty());
  CHECK(!FindEffect("suction_cohesion")->direct_measurement.empty());
  CHECK(FindEffect("rolling_resistance")->direct_measurement.empty());
  CHECK(FindEffect("bond_strength_scatter")->direct_measurement.empty());

  RevealAdvice r;
  r.effect = "membrane_restraint";
  r.unit = "N/m";
  r.why = "its detection limit here, 2.1e4 N/m, is above its bound";
  r.upper = 5000;
  r.direct_measurement = FindEffect("membrane_restraint")->direct_measurement;
  NextTestRow far;
  far.test.words = "record the volume change of the tests at 50, 100, 200 kPa";
  far.detection_limit = 1e4;  // beyond its range
  r.advice.rows = {far};
  CHECK_THAT(RevealWords(r), Contains("none of the further tests simulated would show it") &&
                                 Contains("Measure it directly instead: stretch a strip"));
  NextTestRow near = far;
  near.detection_limit = 3000;  // inside its range
  r.advice.rows = {near};
  CHECK_THAT(RevealWords(r), Contains("to see it, record the volume change") &&
                                 Contains("Or measure it directly: stretch a strip"));
  RevealAdvice rolling = r;
  rolling.effect = "rolling_resistance";
  rolling.direct_measurement.clear();
  rolling.advice.rows = {far};
  CHECK_THAT(RevealWords(rolling), !Contains("directly"));

  // The self-test's judgement: a membrane no further test shows at its
  // strength is reported unseen with the direct measurement; without one it
  // is not reported at all.
  auto judge = [](const RevealAdvice& x) {
    DiagnosisSummary ds;
    ds.reveal = {x};
    SelftestCase c;
    c.concealed = x.effect;
    c.truth_value = 1500;
    JudgeSelftestCase(ds, &c);
    return c;
  };
  r.advice.rows = {far};
  SelftestCase c = judge(r);
  CHECK(c.reported_unseen);
  CHECK_THAT(c.reported_test, Contains("measure it directly: stretch a strip"));
  CHECK(std::isnan(c.reported_limit));
  CHECK(c.passed_issue30);
  r.direct_measurement.clear();
  CHECK(!judge(r).passed_issue30);
  // A further test that detects it at the concealed strength is preferred.
  r.direct_measurement = FindEffect("membrane_restraint")->direct_measurement;
  near.detection_limit = 1200;
  r.advice.rows = {far, near};
  c = judge(r);
  CHECK(c.reported_test == near.test.words);
  CHECK(c.reported_limit == 1200);
}
