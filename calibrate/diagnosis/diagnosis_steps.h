// The diagnosis' steps, each a function of explicit inputs to an explicit
// output (diagnosis.h runs them in order):
//   PrepareDiagnosis  the problem: the calibrated point, free parameters,
//                     candidates, which tests' volume change is compared;
//   Locate            the model's residuals, the noise model, the windows;
//   TakeFingerprints  each free parameter's and candidate's response;
//   ScoreCandidates   the score test of every candidate (no runs);
//   ModelMissing      switch on, refit, keep on BIC; then the next.
// Every model run goes through a ResidualEvaluator, which turns parameter
// points into residual vectors through a ModelEvaluator.
#pragma once
#include <fmt/format.h>

#include <Eigen/Dense>
#include <algorithm>
#include <map>
#include <string>
#include <vector>

#include "calibrate/diagnosis/diagnosis.h"
#include "calibrate/model_evaluator.h"

namespace demcal {

// Volumetric-strain residuals are in units of 1e-3, so their sizes read
// like the kPa of q's in the tables (whitening makes the unit irrelevant to
// the statistics).
inline constexpr double kVolumetricUnit = 1e3;

// The diagnosis' words: a value to 3 significant digits, and the unit
// after it (" Pa"; nothing for a dimensionless one, "-").
inline std::string G(double v) { return fmt::format("{:.3g}", v); }
inline std::string Unit(const std::string& u) { return u.empty() || u == "-" ? "" : " " + u; }

struct DiagnosisProblem {
  const LabData* lab = nullptr;
  DiagnosisOptions options;
  ModelParameters params;  // as given (--params)
  // The calibrated point, nothing free; the free parameters' values are
  // pinned so that their unit coordinates map back to the file's values
  // exactly (the calibration's own runs, which its journal serves).
  ParameterSpace space;
  std::vector<std::string> free;
  std::map<std::string, double> unit;  // exact unit coordinates of `space`
  std::vector<const EffectDefinition*> candidates;
  std::vector<std::string> model_effects;  // on in the params file
  std::vector<size_t> volumetric_tests;    // tests whose volumetric strain is compared
  TestRunSettings settings;
  // The pre-screen's tests (every test at the middle recorded sigma3) and
  // their indices in *lab; empty when there is no pre-screen.
  LabData screen_lab;
  std::vector<size_t> screen_tests;
  // Cross-validation (DiagnosisOptions::hold_out): per recorded test,
  // whether it is held out whole, and whether every test's volume change is.
  std::vector<bool> held_tests;
  bool held_volumetric = false;
  bool cross_validated() const {
    return held_volumetric ||
           std::find(held_tests.begin(), held_tests.end(), true) != held_tests.end();
  }
};
// Throws for options that are not valid, recordings the model cannot run,
// params outside the calibration's space, and a candidate that the params
// already switch on.
DiagnosisProblem PrepareDiagnosis(const LabData& lab, const ModelParameters& params,
                                  const DiagnosisOptions& options);

// One point's curves and residuals (kPa, simulation - recording,
// test-major, then the volumetric blocks in kVolumetricUnit).
struct Evaluated {
  bool ok = false;
  std::string error;
  std::vector<TestFit> fits;
  Eigen::VectorXd r;
};

// One point's runs on the tests of `on` (laid out as TestRequests orders
// them, `seeds` per test) as curves, and as residuals when `on` is the
// problem's own recordings.
Evaluated ResidualsOf(const DiagnosisProblem& problem, const LabData& on,
                      const std::vector<DemResult>& runs, size_t seeds);

class ResidualEvaluator {
 public:
  ResidualEvaluator(const DiagnosisProblem& problem, ModelEvaluator& model)
      : p_(problem), model_(model) {}
  // Points (full parameter spaces) on the problem's tests, one batch.
  std::vector<Evaluated> Evaluate(const std::vector<ParameterSpace>& points,
                                  const std::vector<uint64_t>& seeds);
  // Point i on the tests of labs[i] (the problem's or a subset, e.g. the
  // pre-screen's), one batch; residuals only for points on the problem's.
  std::vector<Evaluated> EvaluateOn(const std::vector<ParameterSpace>& points,
                                    const std::vector<const LabData*>& labs,
                                    const std::vector<uint64_t>& seeds);
  int evaluations() const { return evaluations_; }
  ModelEvaluator& model() { return model_; }

 private:
  const DiagnosisProblem& p_;
  ModelEvaluator& model_;
  int evaluations_ = 0;
};

// A strain window of one test's block of the residual vector.
struct ResidualCell {
  size_t test = 0;
  int window = 0;           // index into kDiagnosisWindows
  Eigen::Index offset = 0;  // of the test's block in the residual vector
  bool volumetric = false;  // a volumetric-strain block (else q)
  std::vector<int> points;  // indices into the residual vector
};
inline constexpr const char* kDiagnosisWindows[] = {"initial", "pre-peak", "peak", "post-peak"};

// Window of every grid point of a test, from the recorded peak strain ep:
// initial <= 0.25 ep < pre-peak <= 0.8 ep < peak <= 1.2 ep < post-peak.
std::vector<int> WindowOfPoints(const TestFit& fit);
// The recording's white scatter: var(y[j+1] - 2 y[j] + y[j-1]) / 6.
double WhiteVariance(const std::vector<double>& y);

// The noise of the residuals: the reruns' realisations, the recordings'
// white scatter and a floor, as point weights, and the window cells.
struct NoiseModel {
  std::vector<Eigen::VectorXd> realisations;  // per noise seed (kPa, rescaled)
  Eigen::VectorXd white_kpa2, weight;
  std::vector<ResidualCell> cells;
  // Per-cell mean of a residual-like vector.
  std::vector<double> CellMeans(const Eigen::VectorXd& v) const;
  // Per-cell s.d. of a residual's cell mean under the noise: the
  // realisations' cell means and the white scatter over the cell's points.
  std::vector<double> CellNoise() const;
  // BIC on the whitened window means with k fitted parameters.
  double Bic(const Eigen::VectorXd& r, int k) const;
  // The realisations whitened, without the fingerprint seed's own (not
  // independent of the fingerprints).
  std::vector<Eigen::VectorXd> WhitenedIndependent() const;
  Eigen::VectorXd WhiteWhitened() const;
};

// The noise model of the residuals at `base` (the model on the packing
// seeds) from the reruns' residuals on the noise seeds (rescaled for
// DiagnosisOptions::recording_replicates), the recordings' white scatter and
// the floor; the mean point noise of each test's q into *noise_sd_kpa.
NoiseModel MeasureNoise(const DiagnosisProblem& problem, const Evaluated& base,
                        const std::vector<Eigen::VectorXd>& reruns,
                        std::vector<double>* noise_sd_kpa);

struct LocateResult {
  Evaluated base;  // the model on its packing seeds
  NoiseModel noise;
  // The model on the first noise seed (the fingerprints' base run).
  Eigen::VectorXd fingerprint_base_r;
  std::vector<TestFit> fingerprint_base_fits;
  std::vector<LocatedWindow> windows;
  std::vector<std::vector<double>> residual_kpa;  // per test, q only
  std::vector<double> noise_sd_kpa;               // mean point noise per test
  double bic_before = 0;
};
LocateResult Locate(const DiagnosisProblem& problem, ResidualEvaluator& evaluator,
                    const DiagnosisLog& log);

// The residual rows held out of the fit (all false when not
// cross-validated), from the noise model's cells.
std::vector<bool> HeldRows(const DiagnosisProblem& problem, const NoiseModel& noise);
// Cross-validation, once the free parameters' Jacobian is known: each held
// window's mean and noise become those of the held rows' prediction error
// after the free parameters' (linearised, weighted) fit to the other rows,
// and `exceeds` is judged on them; every window's held_out is set.
void LocateHeldOut(const DiagnosisProblem& problem, const Eigen::MatrixXd& free_jacobian,
                   LocateResult* located);
// "sigma3 200 kPa, 0 layers: q, volume change" per test, of what was fitted
// and of what was held out.
void DescribeHoldOut(const DiagnosisProblem& problem, std::vector<std::string>* fitted,
                     std::vector<std::string>* held);

// The space of a model step: the free parameters plus `effects`, each
// effect's range [neutral, min(upper, typical / free_step)], or up to the
// top `widened` gives it (a refit that ended at its range's top, widened
// towards the bound; model_step.cpp).
ParameterSpace ModelSpace(const DiagnosisProblem& problem, const ParameterSpace& at,
                          const std::vector<const EffectDefinition*>& effects,
                          const std::map<std::string, double>& widened = {});
// Unit coordinates of `s`'s free parameters: those in `unit`, others 0.
std::vector<double> UnitStart(const ParameterSpace& s, const std::map<std::string, double>& unit);

struct Fingerprints {
  Eigen::MatrixXd free_jacobian;  // per unit coordinate of each free parameter
  // Per candidate: the response at its step (kPa), whether its runs
  // succeeded, the step (value - neutral, and in unit coordinates of its
  // model space), the point of the step, a linearised response (empty =
  // finite difference), and the pre-screen's verdict.
  std::vector<Eigen::VectorXd> response;
  std::vector<bool> ok;
  std::vector<std::string> error;
  std::vector<double> step_value, unit_step;
  std::vector<ParameterSpace> step_point;
  std::vector<Eigen::VectorXd> linearised;
  std::vector<bool> screened;
  std::vector<double> prescreen_rms, prescreen_ratio;
  double chaos_rms_kpa = 0;  // 0 = not measured
};
// The free parameters' finite-difference points at the calibrated point: a
// step of free_step in each unit coordinate (backwards where it would leave
// [0, 1]); the steps into *steps.
std::vector<ParameterSpace> FreeSteps(const DiagnosisProblem& problem, std::vector<double>* steps);
Fingerprints TakeFingerprints(const DiagnosisProblem& problem, const LocateResult& located,
                              ResidualEvaluator& evaluator, const DiagnosisLog& log);

// Score tests of the candidates not in `on` at residual r (kPa); the
// effects already on join the free parameters' Jacobian. Best first.
std::vector<CandidateScore> ScoreCandidates(const DiagnosisProblem& problem,
                                            const LocateResult& located,
                                            const Fingerprints& fingerprints,
                                            const Eigen::VectorXd& r,
                                            const std::vector<size_t>& on);

struct ModelResult {
  std::vector<ModelStep> steps;
  std::vector<EffectRequest> verdict;
  std::vector<TestFit> after;
  double bic_after = 0;
  ModelParameters params_after;
  UnconvergedCalibration unconverged;
};
// `flagged`: the calibrated point has CompensationFlags (see
// DiagnosisOptions::flagged_refit_candidates).
ModelResult ModelMissing(const DiagnosisProblem& problem, const LocateResult& located,
                         const Fingerprints& fingerprints,
                         const std::vector<CandidateScore>& ranking, ResidualEvaluator& evaluator,
                         const DiagnosisLog& log, bool flagged = false);

// The profile intervals of DiagnosisOptions::intervals at the calibrated
// point (a batch of profile_points runs each, and one finite difference for
// a parameter of an effect on in --params).
std::vector<ParameterInterval> IntervalsAt(const DiagnosisProblem& problem,
                                           const LocateResult& located,
                                           const Fingerprints& fingerprints,
                                           ResidualEvaluator& evaluator, const DiagnosisLog& log);

// The verdict in a sentence or three, then what the calibration may have
// absorbed (DiagnosisSummary::compensation, mimicked).
std::string PlainWords(const DiagnosisSummary& summary, const DiagnosisOptions& options);
// The verdict's part alone.
std::string VerdictWords(const DiagnosisSummary& summary, const DiagnosisOptions& options);

// The step's curves against `before` (the same tests, in order) in the
// user's terms: fills the step's mean RMSE / peak before and after and the
// number of curves that got worse; true when the mean did not rise.
bool CurvesImprove(const std::vector<TestFit>& before, ModelStep* step);

// Whether the recordings exclude the effect's absence: false when its
// profile interval includes the neutral value, or the free parameters
// reproduce the profiled response ("not bounded"); true when there is no
// profile to say otherwise (profile_points = 0, failed runs). The profile's
// critical value counts the noise estimate's few degrees of freedom, BIC
// treats the noise as known: on the self-test's null case (nothing
// concealed, 4 noise packings) a platen friction lowered BIC by 4.5 below
// the null refit while its 95% interval was 0 to 0.616.
bool AbsenceExcluded(const ProfiledInterval& interval);

}  // namespace demcal
