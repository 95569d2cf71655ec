// `demcal diagnose`: where do simulation and recordings differ, which
// physics left out of the model explains it, and does adding it help?
//   1. locate: residuals per test and strain window against a noise floor
//      (reruns on other packing seeds + the recordings' own scatter);
//   2. name:   each candidate effect's fingerprint (finite difference from
//      its neutral value, common random numbers) and the score test for the
//      omitted term (calibrate/omitted_effect_score.h), ranked;
//   3. model:  the best significant candidate switched on and refitted with
//      the free parameters (Ceres), kept only if BIC improves; then a second;
//   4. show:   before/after fits, BIC, the fitted parameter with its standard
//      error (runs/files/diagnosis_report.h writes them).
// The steps are functions with their own inputs and outputs
// (diagnosis_steps.h); this header is the whole diagnosis and its options.
// Every model run goes through a ModelEvaluator: the job in
// runs/jobs/diagnosis_job.h gives it the journaled executor, so a killed
// diagnosis resumes with --resume and repeated points cost nothing.
#pragma once
#include <cstdint>
#include <functional>
#include <string>
#include <utility>
#include <vector>

#include "calibrate/model_parameters.h"
#include "calibrate/parameter_space.h"
#include "kernel/effects/effect.h"
#include "objectives/curve_objective.h"
#include "objectives/lab_data.h"

namespace demcal {

struct DiagnosisOptions {
  // DEM tests (as the calibration that made --params ran them).
  double scale = 3.0, strain = 0.15, inertial_number = 8e-4;
  // The platens' start from rest over this strain (TriaxialOptions::
  // loading_ramp_strain). The calibration's target-scale (bridge) and
  // full-scale runs start over 0.002: a diagnosis of bridged parameters at
  // their scale must too, or the start-up stress wave (90 kPa falling to
  // 70 by 0.33% at scale 1; performance.md) reads as a mismatch in the
  // initial window. 0 = an abrupt start, as at the calibration's scale.
  double loading_ramp_strain = 0;
  std::vector<uint64_t> packing_seeds = {1};  // the model's curves (CRN)
  // Other packings: the first carries the fingerprints (finite differences),
  // all measure the noise floor, all but the first the score test's variance.
  std::vector<uint64_t> noise_seeds = {2, 3, 4, 5};
  // Multi-fidelity: the fingerprints (the free parameters' Jacobian, each
  // candidate's response, the chaos probe and the pre-screen) from runs at
  // this coarser scale, as finite differences against a base run there; the
  // residuals, the noise floor, the linearised boundary fingerprints and the
  // model step's runs stay at `scale`. What the scale bridge assumes
  // (calibration.md): the cheap model gives the direction, the target
  // scale the truth. 0 = scale (every run at `scale`).
  double fingerprint_scale = 0;
  // The packings of those cheap fingerprints, averaged (each point's curves
  // are the mean over them, so the chaos in a fingerprint falls as
  // 1/sqrt(n)); empty = the first noise seed. Only with fingerprint_scale.
  std::vector<uint64_t> fingerprint_seeds;
  // Candidate effects; empty = every effect in the table.
  std::vector<std::string> effects;
  // Parameters the calibration fitted (projected out of the score test and
  // refitted in the model step); empty = the clay stage's five plus the
  // grid-soil friction when reinforced tests are recorded.
  std::vector<std::string> free;
  // Specimens behind each recorded curve (1 for lab tests; the self-test's
  // recordings may average several packings): scales the noise floor.
  int recording_replicates = 1;
  int grid_points = 31;    // residual points per test
  double free_step = 0.1;  // finite-difference step of the free parameters (unit coordinates)
  double alpha = 0.01;     // significance of the score test
  // Power of the detection limits: the smallest strength each candidate's
  // score test detects at alpha with this probability.
  double detection_power = 0.8;
  int max_effects = 2;  // effects added at most
  // Significant candidates refitted at each model step, best-ranked first;
  // the step takes the one whose refit has the lowest BIC. 1 = the
  // best-ranked only.
  int refit_candidates = 1;
  // When the calibrated point has free parameters at a search bound or
  // outside their plausible range (CompensationFlags), the calibration did
  // not reach an optimum the linear score test can start from (a large
  // concealed suction ranked membrane restraint first, p 0.001, and suction
  // second, p 0.02, unrefitted): the model step then refits up to this many
  // admissible candidates, significant or not, best-ranked first, and keeps
  // what BIC and the curves ask for as always. 0 = as refit_candidates.
  int flagged_refit_candidates = 4;
  int ceres_iterations = 3;  // model step (frozen Jacobian: one batch each)
  // LM iterations with finite-difference Jacobians at the refit's own point
  // (n + 1 batches each), after the frozen-Jacobian refit; the null refit
  // gets the same. The frozen columns are the response at the neutral value
  // and the calibrated point; a saturating effect's refit then stops short
  // in the valley it shares with the free parameters
  // (docs/studies/diagnosis_selftest.md, "Session 16"). 0 = none.
  int polish_iterations = 0;
  double min_bic_drop = 2;  // an effect is kept when BIC falls by this much
  // When --params has free parameters outside their plausible range
  // (CompensationFlags), diagnose again with each of them held at its
  // nearest plausible value and out of the free list, refitting up to 3
  // significant candidates: what the implausible value absorbed can then
  // show. Its verdict is taken when its BIC is not worse than the calibrated
  // point's result (its start when it found nothing) by min_bic_drop.
  // false = say so, do not test.
  bool hold_implausible = true;
  // The refitted effect's interval from its profile (profile_interval.h):
  // the model at this many more values of it over its range (the others
  // predicted by a Gauss-Newton step on the frozen Jacobian, one batch),
  // with the null refit and the refit as two more points. 0 = none (only the
  // linearised standard error, which misses a response that saturates).
  int profile_points = 5;
  // Batches of damped Gauss-Newton steps of the other free parameters at
  // the profile's points its interval excludes while the others are off
  // their best there (model_step.cpp); 0 = their first-order move only.
  int profile_refits = 3;
  double interval_level = 0.95;
  // The next test to run when the top two explanations are not separated
  // (next_test.h): the kinds of further lab test offered, any of
  // NextTestKinds(); empty = no recommendation (no runs for it).
  std::vector<std::string> next_tests = {"volume_change", "sigma3", "reinforced"};
  // Candidates that are not observable in these recordings (mimicked by
  // the free parameters, or under their detection limit at their strongest)
  // for which the same menu is simulated to say which further test would
  // show them, largest response first (RevealUnseen). 0 = none. Costs the
  // menu's runs once plus one run per test and candidate. 8 covers every
  // candidate that acts on plain tests: with 3, the DEM user workflow's
  // concealed membrane (the fourth largest response of six unseen) was
  // left out of what the verdict says cannot be seen.
  int reveal_candidates = 8;
  // Compare each candidate's refit with the same refit without it (doubles
  // the model step's cost); false = against the starting point only.
  bool null_refit = true;
  // The null refit repeated from its own end while a round lowers BIC by
  // min_bic_drop or more, up to this many rounds: the score test and the
  // BIC comparison assume the model without the candidate at its optimum,
  // and three frozen-Jacobian iterations from an unconverged calibration
  // leave it short (DEM user workflow: 83 -> 65 in one round, a further 49
  // -> 33 a step later, so a candidate "beat" a null refit that had not
  // finished). A converged start costs one round, as before.
  int null_refit_rounds = 3;
  // Parameters whose profile interval at the calibrated point is reported
  // (diagnosis.json "intervals", the report): free parameters, or
  // effect.NAME.PARAM of an effect on in --params (e.g. the params_after.toml
  // of a diagnosis that kept it). Anything else is refused before any run.
  std::vector<std::string> intervals;
  // A candidate's fingerprint must be this many times the chaos probe's
  // difference (rms) to be tested; 0 = no screen. A fingerprint is the
  // effect's response s plus divergence c, rms sqrt(s^2 + c^2): sqrt(2) asks
  // for a response at least as large as the divergence in it.
  double min_signal_to_chaos = 1.4142135623730951;
  // Pre-screen of the finite-difference fingerprints: each candidate runs
  // first on the tests at one recorded sigma3 (the middle one, every layer
  // count), where the chaos probe is measured too; one whose response there
  // is under this many times the probe's is not run on the other tests and
  // is reported as pre-screened (not tested). A fingerprint that is pure
  // divergence has a ratio near 1 (two independent divergences); 1.2 lets
  // through a response of 2/3 of the divergence (sqrt(1 + 0.66^2)), below
  // the full screen's 1 (sqrt(2)), so a candidate near that is still run in
  // full. Seed data: the four candidates the full screen rejects (0.86-1.09
  // there) read 1.02-1.18 on the 100 kPa tests. 0 = every candidate on every
  // test.
  double prescreen_signal_to_chaos = 1.2;
  // Fingerprints of the boundary effects (membrane_restraint,
  // undrained_pore_pressure) linearised from the fingerprint seed's own run
  // (boundary_fingerprint.h): no second run, no divergence, so no chaos
  // screen. false = finite differences for them as for every other effect.
  bool linearised_boundary = true;
  // Residuals of the volumetric strain too (x 1e3, whitened by their own
  // noise like q's), for every test whose recording has it: the membrane,
  // the pore pressure and rolling resistance change the volume response in
  // ways the clay parameters' q response does not mimic. false = q only.
  bool use_volumetric = true;
  // Cross-validation: recordings the free parameters are not fitted to; the
  // mismatch is located and the candidates tested on them alone, as errors
  // of what the fit to the others predicts (ScoreOmittedEffectHeldOut; the
  // fit linearised on the free parameters' Jacobian, so the test is valid
  // from any calibrated point; calibrate the start without them, e.g.
  // `demcal calibrate --hold-out`, so that the calibration cannot absorb
  // an effect there either). Each entry: "sigma3=KPA" (the tests at that
  // confining pressure), "layers=N" (the tests with N layers) or
  // "volumetric" (the volume change of every test). The model step refits
  // on every recording as without. Empty = none.
  std::vector<std::string> hold_out;
  double noise_floor_relative = 0.005;  // smallest point noise, x recorded peak
  double locate_z = 2.0;                // a window "exceeds the noise" beyond this many s.d.
  bool IsValid(std::string* error) const;
};

// One test's strain window.
struct LocatedWindow {
  double sigma3_kpa = 0;
  int layers = 0;
  std::string window;  // initial | pre-peak | peak | post-peak
  // "deviator_stress" (residual in kPa) or "volumetric_strain" (in 1e-3).
  std::string observable = "deviator_stress";
  double strain_from = 0, strain_to = 0;
  double mean_residual_kpa = 0;  // simulation - recording
  double noise_kpa = 0;          // s.d. of that mean under the noise
  bool exceeds = false;          // |mean| > locate_z x noise
  // Held out of the fit (DiagnosisOptions::hold_out): the mean and noise
  // are then those of the error of the fit to the other recordings'
  // prediction (linearised), not of the residual at the calibrated point.
  bool held_out = false;
};

struct CandidateScore {
  std::string effect, parameter, unit, description;
  double step = 0;  // fingerprint step (the parameter's value there)
  bool ok = true;   // fingerprint runs succeeded
  std::string error;
  double statistic = 0, p_value = 1, explained_fraction = 0;
  double estimate = 0, estimate_se = 0;         // linearised parameter value and s.e.
  bool identifiable = true, admissible = true;  // admissible: estimate > neutral
  double fingerprint_rms_kpa = 0;               // size of the response at the step
  // Fingerprint rms over the chaos probe's; admissible only when at least
  // DiagnosisOptions::min_signal_to_chaos.
  double signal_to_chaos = 0;
  bool above_chaos = true;
  // "linearised" (from the base run, no chaos in it), "finite_difference",
  // or "prescreened" (run only on the pre-screen's tests, where its response
  // was under DiagnosisOptions::prescreen_signal_to_chaos times the chaos;
  // fingerprint_rms_kpa and signal_to_chaos are then those tests').
  std::string fingerprint_method = "finite_difference";
  std::vector<std::string> explains;  // "sigma3 50 kPa, 0 layers, peak", ...
  // The smallest strength these recordings detect (score test at alpha,
  // DiagnosisOptions::detection_power; linearised at the fingerprint), as
  // the parameter's value (neutral + limit; infinite when the free
  // parameters reproduce the effect), and whether any admissible strength
  // reaches it: when none does, `not_observable` says why.
  double detection_limit = HUGE_VAL;
  bool observable = true;
  std::string not_observable;
};

// A parameter's interval from the profile of the objective along it
// (profile_interval.h) at DiagnosisOptions::interval_level: every value the
// recordings do not reject (method "profile"; "none: ..." when it could not
// be taken, "not bounded: ..." when the free parameters reproduce the
// profiled response). Open at an end that is the parameter's range's: below
// (for an effect its neutral value: the recordings do not exclude its
// absence) or above (they do not bound it).
struct ProfiledInterval {
  double lo = 0, hi = 0, level = 0.95;
  bool open_below = false, open_above = false;
  std::string method = "none";
  struct Point {
    double value = 0, z = 0;  // s(theta) / sd at the point (profile_interval.h)
  };
  std::vector<Point> profile;
  int evaluations = 0;  // the profile's runs
  // Points whose others were refitted (profile_refits), counted per batch.
  int refitted_points = 0;
  // An end the refits did not settle: the point beyond it was still being
  // refitted (its objective falling) when profile_refits ran out, so the
  // interval is widened to the range's end there; `settled_lo`/`hi` are the
  // profile's own ends.
  bool unsettled_below = false, unsettled_above = false;
  double settled_lo = 0, settled_hi = 0;
  // The top of the profiled range. Open above, `hi` is the parameter's own
  // bound when that lies beyond (an effect's range is searched to typical /
  // free_step): the strengths above were not run, so not excluded.
  double searched_hi = 0;
  // No profile run inside the accepted piece fits (the score changes sign
  // between two runs that both reject): lo and hi are those runs.
  bool between_runs = false;
  // More than one: the profile is not monotone and the interval is the hull
  // of these pieces, each of which fits (profile_interval.h).
  std::vector<std::pair<double, double>> regions;
};

struct ModelStep {
  std::string effect, parameter, unit;
  double value = 0;
  ProfiledInterval interval;  // of `value`
  // Secondary: a linearised standard error, "refit Jacobian" (a polished
  // refit's own linearisation at its point) or "linearised at the start"
  // (the score test's estimate at the neutral value; too small where the
  // response saturates, docs/studies/diagnosis_selftest.md).
  double se = 0;
  std::string se_method;
  double bic_before = 0, bic_after = 0;
  // The same refit without this effect (the free parameters and the effects
  // already kept): the effect is kept only if it beats this too.
  double bic_null = 0;
  int null_evaluations = 0;
  std::vector<TestFit> fits_null;
  bool kept = false;
  // The profile's refits found a point below the refit's: `value`, `fits`,
  // `point` and `bic_after` are that point's (the interval's centre); `se`
  // stays the refit's.
  bool refit_by_profile = false;
  int evaluations = 0;
  std::vector<TestFit> fits;  // at the refitted point
  // The refitted point and the null refit's (empty space when none): what
  // the next-test advice simulates.
  ParameterSpace point, null_point;
  // In the user's terms: the mean RMSE / recorded peak over the tests before
  // the step and at the refitted point, and on how many curves it rose. An
  // effect the window statistic (BIC) asks for is kept only if the curves do
  // not get worse on average; otherwise `disagreement` says so.
  double mean_rmse_relative_before = 0, mean_rmse_relative_after = 0;
  int curves_worse = 0;
  std::string disagreement;
  std::string optimizer_message;
  // The other contenders refitted at this step (refit_candidates > 1), whose
  // BIC was higher than this effect's.
  struct Alternative {
    std::string effect;
    double value = 0, bic_after = 0;
    int evaluations = 0;
    double se = 0;  // as ModelStep's
    std::string se_method;
    ParameterSpace point;  // its refitted point
  };
  std::vector<Alternative> alternatives;
};

// One further lab test (next_test.h): its DEM tests (one for a new sigma3,
// the recorded tests for a channel they lack) and which channels of them
// count (deviator_stress, volumetric_strain).
struct NextTestOption {
  std::string kind;   // volume_change | sigma3 | reinforced
  std::string words;  // "record the volume change of the tests at 50 kPa, ..."
  std::vector<std::pair<double, int>> tests;  // (sigma3 kPa, layers)
  bool q = true, volumetric = false;
};

// One further lab test of the menu and how far it would set the two
// explanations apart.
struct NextTestRow {
  NextTestOption test;
  // sqrt(sum over the test's windows of (difference of the window means /
  // their noise s.d.)^2) after the free parameters moved to absorb what
  // they can of the difference without spoiling the present fit; and
  // before that move (an upper bound).
  double separation = 0, separation_before_refit = 0;
  int windows = 0, runs = 0;
  bool ok = true;
  std::string error;
  // For a candidate these recordings cannot see (RevealAdvice): the
  // smallest strength the recordings plus this test would detect
  // (linearised); infinite when it does not show.
  double detection_limit = HUGE_VAL;
};
struct NextTestAdvice {
  std::string a, b;               // the two explanations' effects; "" = the free parameters alone
  double bic_a = 0, bic_b = 0;    // their BIC on these recordings
  std::string why;                // why they are not separated
  std::vector<NextTestRow> rows;  // best first
  std::vector<std::string> not_offered;  // "kind: reason"
  int runs = 0;                          // model runs made for the advice
};

// A candidate these recordings cannot see, and the further tests that
// would show it (next_test.h, RevealUnseen).
struct RevealAdvice {
  std::string effect, parameter, unit;
  // Not observable here (CandidateScore::observable false), or observable
  // but with a typical strength under its detection limit, or (unresolved)
  // refitted by a model step and not kept with an interval that includes
  // its absence; why.
  bool observable = false, unresolved = false;
  std::string why;
  double neutral = 0, simulated = 0, upper = 0;  // simulated: its strength in the advice
  NextTestAdvice advice;                         // a: the effect, b: "" (the calibrated point)
  // The effect's EffectDefinition::direct_measurement ("" = none): what
  // measures it outside the curves, said with the further tests.
  std::string direct_measurement;
};

// The free parameters refitted without a further effect (the model step's
// null refit), when at its end no candidate was significant any more: the
// mismatch located at the start was the calibration's — it had not reached
// its optimum — not missing physics. DiagnosisSummary::after and
// params_after are then the refit's.
// A parameter's interval asked for with DiagnosisOptions::intervals, from
// its profile at the calibrated point (as ModelStep's interval).
struct ParameterInterval {
  std::string parameter, unit;
  double value = 0;  // at the calibrated point
  ProfiledInterval interval;
  int evaluations = 0;  // the profile's runs and, for an effect, its finite difference
};

struct UnconvergedCalibration {
  bool found = false;
  double bic_before = 0, bic_after = 0;
  int evaluations = 0;
  // The best remaining candidate at the refit's end and its p-value.
  std::string strongest;
  double strongest_p = 1;
};

struct DiagnosisSummary {
  std::vector<std::string> free, candidates;
  std::vector<std::string> model_effects;  // on in the params file, not candidates
  std::vector<TestFit> before, after;
  std::vector<LocatedWindow> windows;   // every window; `exceeds` marks the located ones
  std::vector<CandidateScore> ranking;  // best first
  std::vector<ModelStep> steps;
  std::vector<EffectRequest> verdict;  // effects kept (empty: nothing missing)
  UnconvergedCalibration unconverged;
  std::vector<ParameterInterval> intervals;  // DiagnosisOptions::intervals
  // The free parameters --params left at a search bound or outside their
  // plausible range (CompensationFlags), and the candidates whose response
  // (not zero: an effect that does not act here is not mimicked) the free
  // parameters reproduce on these recordings: together, what the
  // calibration may have absorbed. The verdict's words say both.
  std::vector<CompensationFlag> compensation;
  std::vector<std::string> mimicked;
  // The held pass (DiagnosisOptions::hold_implausible): the parameters held
  // and at what value, and that pass's own summary (0 or 1 of them);
  // `held_taken` when its verdict became this one's (the calibrated
  // point's own is then in verdict_at_calibrated).
  std::vector<std::pair<std::string, double>> held;
  std::vector<DiagnosisSummary> held_pass;
  bool held_taken = false;
  std::vector<EffectRequest> verdict_at_calibrated;
  // The next test to run (0 or 1): when the last model step's top two
  // explanations are not separated (DiagnosisOptions::next_tests).
  std::vector<NextTestAdvice> next_test;
  // What these recordings cannot see and what would show it
  // (DiagnosisOptions::reveal_candidates).
  std::vector<RevealAdvice> reveal;
  ModelParameters params_before, params_after;
  double bic_before = 0, bic_after = 0;
  // With DiagnosisOptions::hold_out: which recordings the free parameters
  // were fitted to and which were held out ("sigma3 200 kPa, 0 layers: q,
  // volume change"); both empty without.
  std::vector<std::string> fitted_recordings, held_out_recordings;
  std::string plain_words;  // the verdict in a sentence or three
  // The residual map: per test, grid strain and residual [kPa] before.
  std::vector<std::vector<double>> residual_kpa;
  std::vector<double> noise_sd_kpa;  // mean point noise per test
  // Rms difference of a 1e-9 move of the free parameters from its base run
  // on the fingerprint seed: the chaos in every fingerprint (0 = not measured).
  double chaos_rms_kpa = 0;
  size_t dem_runs = 0, journal_hits = 0;
  size_t imported_runs = 0;  // of the journal hits, runs of the reused journals
  int evaluations = 0;
  double wall_time_s = 0;
};

// Whether the held pass's result replaces the calibrated point's
// (DiagnosisSummary::held_taken): an effect found with plausible parameters
// unless its BIC is worse by more than min_bic_drop; no effect with
// plausible parameters when the calibrated point named one and the held
// pass fits at least as well.
bool TakeHeldPass(const DiagnosisSummary& at_calibrated, const DiagnosisSummary& held,
                  double min_bic_drop);

class ModelEvaluator;
using DiagnosisLog = std::function<void(const std::string&)>;

// The four steps on `lab` from the calibrated `params`, every model run
// through `evaluator`. Throws for options that are not valid, recordings
// the model cannot run, and params outside the calibration's space.
DiagnosisSummary Diagnose(const LabData& lab, const ModelParameters& params,
                          const DiagnosisOptions& options, ModelEvaluator& evaluator,
                          const DiagnosisLog& log);
// The same on a problem PrepareDiagnosis made (diagnosis_steps.h): a caller
// that checks the input before it opens anything prepares it once.
struct DiagnosisProblem;
DiagnosisSummary Diagnose(const DiagnosisProblem& problem, ModelEvaluator& evaluator,
                          const DiagnosisLog& log);

// A step's interval in words: "95% interval 3.1e+06 to 8.2e+06 Pa from the
// profile", with what an open end means, or why there is none.
std::string DescribeInterval(const ModelStep& step);
// The same for any parameter (effect: its lower end is the effect's absence).
std::string DescribeInterval(const ProfiledInterval& interval, const std::string& unit,
                             bool effect = false);

// The default free list for `lab` (see DiagnosisOptions::free).
std::vector<std::string> DefaultDiagnosisFree(const LabData& lab);

}  // namespace demcal
