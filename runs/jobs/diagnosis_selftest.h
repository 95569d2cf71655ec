// `demcal diagnose-selftest`: proof on concealed effects. For each effect,
// recordings made by demcal with it switched on (another packing seed,
// Gaussian noise), a calibration without it (Ceres on the free parameters,
// from the true values), then the diagnosis. A case passes when the
// diagnosis names the concealed effect, halves the RMSE and recovers the
// effect's parameter within 25%; the case without an effect passes when
// nothing is reported missing. Writes selftest.json and selftest.md
// (confusion matrix and recovery table).
#pragma once
#include <cstdint>
#include <string>
#include <vector>

#include "runs/files/params_file.h"
#include "runs/jobs/diagnosis_job.h"

namespace demcal {

struct SelftestOptions {
  ModelParameters truth;  // the true micro-parameters (default: Table 5)
  std::vector<double> sigma3_kpa = {50, 200};
  std::vector<int> layers = {0, 2};
  std::vector<std::string> effects;  // concealed, one per case; empty = every effect
  bool null_case = true;             // also a case with no effect
  double strength = 1.0;             // concealed value = strength x the effect's typical value
  std::vector<uint64_t> truth_seeds = {101};
  // Recordings on the model's own packing seeds (no packing noise between
  // recordings and model, only the added noise): not the issue's protocol
  // but a probe of what the curves determine when the packings do not
  // differ (docs/studies/diagnosis_selftest.md, "Session 16").
  bool common_packings = false;
  double noise_kpa = 1.0;  // s.d. of the recordings' noise
  // Recordings with the volumetric strain too (and its noise s.d. [-]).
  bool volumetric = false;
  double noise_volumetric = 1e-4;
  int points = 61;
  bool calibrate = true;  // calibrate without the effect first (else diagnose at the truth)
  int calibration_iterations = 2;
  // Scale, strain, seeds, candidates (out_dir per case). Scale 4 and 10 LM
  // iterations per refit, not diagnose's 3 (kept there for the seed
  // diagnosis's 30 min): at scale 4 an iteration costs seconds, and a
  // concealed pore pressure's K_w/n was 4.13, 4.54 and 4.79 MPa (truth 6)
  // after 3, 6 and 10 (docs/studies/diagnosis_selftest.md, session 10). Two polish
  // iterations, so that the recovery table's standard error is the refit's
  // own, not the linearised one at the neutral value, which was 7x too small
  // on the rolling case (session 16).
  DiagnosisJobOptions diagnosis = [] {
    DiagnosisJobOptions d;
    d.scale = 4;
    d.ceres_iterations = 10;
    d.polish_iterations = 2;
    return d;
  }();
  // When a case's diagnosis advises a further test (its top two
  // explanations not separated: DiagnosisSummary::next_test), make that
  // recording too, at the truth and with this protocol, and diagnose again
  // on the recordings with it, the pair's effects the only candidates and
  // both refitted (alpha 0.49): the BIC gap the advice promised, measured.
  bool follow_next_test = true;
  std::string out_dir = "results/diagnose-selftest";
  bool IsValid(std::string* error) const;
};

struct SelftestCase {
  std::string concealed;  // "" = none
  std::string parameter;
  double truth_value = 0;
  std::string named;  // the verdict's first effect, "" = nothing missing
  double recovered = 0;
  // The kept step's interval of `recovered` (ModelStep: from the profile)
  // and whether the truth lies inside it: a recovery outside 25% that the
  // data do not resolve says so. The linearised standard error is kept as a
  // secondary figure (se_method says how it was taken).
  double interval_lo = 0, interval_hi = 0;
  std::string interval_words;
  bool truth_in_interval = false;
  double recovered_se = 0;
  std::string se_method;
  double rmse_before_kpa = 0, rmse_after_kpa = 0;  // over all points of all tests
  bool named_right = false, rmse_halved = false, recovered_ok = false, passed = false;
  std::string top_ranked;
  double top_statistic = 0, top_p = 1;
  // The advice, when there was one: the pair (b "" = no effect), the
  // further test and its expected separation; when followed, the pair's
  // BIC gap (b's BIC - a's: positive prefers a) on the recordings and with
  // the advised test added, and the follow-up's verdict.
  bool advised = false, followed = false;
  std::string next_a, next_b, next_test, next_error, next_named;
  double next_expected_sd = 0;
  double gap_before = NAN, gap_after = NAN;
  // The follow-up's kept step of the concealed effect, when it named it:
  // its value and interval, and whether the truth lies inside.
  double next_recovered = NAN, next_lo = NAN, next_hi = NAN;
  bool next_truth_in_interval = false;
  // Not named, but said: the concealed effect among what the recordings
  // cannot see (DiagnosisSummary::reveal) with a further test that detects
  // it at the concealed strength, or one of the advice's unseparated pair
  // with a test that sets them 2 s.d. apart; the test's words.
  bool reported_unseen = false;
  std::string reported_test;
  double reported_limit = NAN;  // the reveal's detection limit with that test
  // Issue 30's rule: nothing named without an effect; with one, named right
  // with the truth inside the reported interval, or not named (nor another
  // effect) and reported unseen with the test that would show it.
  bool passed_issue30 = false;
  // The detection limit checked (JudgeDetectionLimit): the score test on
  // the concealed effect at the calibrated point (the name step, before any
  // model step), the limit it reports for these recordings (the parameter's
  // value; infinite where not observable), whether the concealed effect was
  // detected (significant at the diagnosis' alpha, admissible, above the
  // chaos), and whether that agrees with the limit: detected at a truth at
  // or above it, not below. At the limit the test detects with the limit's
  // power (80% by default), so a disagreement is expected now and then near
  // it; far from it (a factor 2) one is a wrong limit.
  bool limit_checked = false;
  double concealed_p = NAN, concealed_limit = NAN;
  bool concealed_detected = false, limit_agrees = false;
  double wall_time_s = 0;
  size_t dem_runs = 0;
};

struct SelftestSummary {
  std::vector<SelftestCase> cases;
  int passed = 0;
  int passed_issue30 = 0;
  double wall_time_s = 0;
};

SelftestSummary RunDiagnosisSelftest(const SelftestOptions& options);

// A case's findings from its diagnosis (verdict, interval, RMSE, what was
// reported unseen) and both judgements; `c` holds the concealed effect, its
// truth and the advice FollowAdvice filled.
void JudgeSelftestCase(const DiagnosisSummary& diagnosis, SelftestCase* c);
// The case's detection-limit check (SelftestCase::limit_checked and after)
// from the main pass's ranking; not checked when the concealed effect was
// not a candidate or there is none.
void JudgeDetectionLimit(const DiagnosisSummary& diagnosis, double alpha, SelftestCase* c);

}  // namespace demcal
