// The calibration as library code: its stages (fit, robustness, full
// scale) as functions with explicit inputs and outputs, and Calibrate(),
// which runs a configuration's stages in order. Every model run goes
// through a ModelEvaluator (calibrate/model_evaluator.h); files, journals
// and progress printing are the caller's (runs/jobs/calibration_job.h).
#pragma once
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "calibrate/calibration/calibration_config.h"
#include "calibrate/model_evaluator.h"
#include "calibrate/optimizer.h"
#include "objectives/curve_objective.h"
#include "objectives/lab_data.h"

namespace demcal {

struct CalibrationStageSummary {
  std::string name;
  std::vector<std::string> free;
  int evaluations = 0;
  size_t dem_runs = 0, journal_hits = 0;
  double wall_time_s = 0;
  double objective_start = 0, objective = 0;
  // Objective at the best point and at probes 1e-9 away (the noise floor).
  std::vector<double> noise_objectives;
  double objective_noise_sd = 0;
  std::string global_message, local_message;
  std::vector<TestFit> fits;  // the stage's tests at its best point
  bool tensile = false;
  DemResult tensile_run;
  // Its cost: batches and summed run time (made now or from the journal),
  // and its wall time estimated from those runs' times on this machine's
  // cores and on kRankEstimates MPI ranks (EstimatedWallTime).
  size_t batches = 0;
  double run_time_s = 0, estimated_wall_s_here = 0;
  std::vector<double> estimated_wall_s_on_ranks;
  // The stage's free parameters it left at a search bound or outside their
  // plausible range (CompensationFlags): a clue of missing physics.
  std::vector<CompensationFlag> compensation;
};

// The MPI rank counts the cost is estimated for (rank 0 dispatches).
inline constexpr int kRankEstimates[] = {12, 48, 192};

struct RobustnessRow {
  double sigma3_kpa = 0;
  int layers = 0;
  std::vector<double> peaks_kpa;  // calibration seed first, then the others
  double mean = 0, sd = 0, min = 0, max = 0;
};

struct HistoryRow {
  std::string stage, phase;
  int evaluation = 0;          // over the whole calibration
  std::vector<double> values;  // every parameter of the space, SI
  double objective = 0, best = 0;
  bool ok = false;
};

// A free parameter of the bridge at the target scale, SI.
struct BridgedParameter {
  std::string name, unit;
  double cheap_value = 0;               // the cheap calibration's, the bridge's start
  double value = 0, low = 0, high = 0;  // estimate and interval_level interval
  double dof = 0;
  bool determined = true;
  // The parameters not determined and not probed, when this one is
  // determined: its interval is a linearisation with those at their values,
  // not marginal over them (a far value of an insensitive parameter can
  // open another valley; measured in studies/bridge_known_answer.md).
  std::vector<std::string> conditional_on;
  // Widened to cover another valley that fits as well within the noise.
  bool covers_other_valley = false;
};

// The bridge stage's result: its parameters at the target scale with
// intervals, the fits at both scales, and what it cost.
struct BridgeOutput {
  double target_scale = 0, cheap_scale = 0, interval_level = 0.95;
  ParameterSpace space;  // at the bridged point, nothing free
  CalibrationStageSummary summary;
  ScaleBridgeSummary numerics;
  std::vector<BridgedParameter> parameters;
  // Other valleys the probe checked at the target scale: the free values
  // (in parameters' order), the objective, and whether the noise cannot tell
  // it from the best (then every interval covers it).
  struct Alternative {
    std::vector<double> values;
    double objective = 0;
    bool within_noise = false;
  };
  std::vector<Alternative> alternatives;
  std::vector<std::string> probed;  // the parameters the valley probe ran
  // Other valleys from the cheap calibration's samples, descended at the
  // cheap scale (free values, SI), and the one the bridge ended in (-1: the
  // start's).
  std::vector<std::vector<double>> cheap_valleys;
  int chosen_valley = -1;
  std::vector<TestFit> cheap_start;   // cheap scale at the start
  std::vector<TestFit> target_start;  // target scale at the start (the discrepancy)
  std::vector<TestFit> target;        // target scale at the bridged point
  size_t target_runs = 0;             // scale-target runs asked for (made or from the journal)
  size_t target_runs_made = 0, cheap_runs_made = 0;
  double target_wall_time_s = 0, cheap_wall_time_s = 0;  // in this process
  // The runs' own times, journaled ones included (core-seconds: runs in
  // parallel add up).
  double target_run_time_s = 0, cheap_run_time_s = 0;
  size_t target_particles = 0;
};

struct CalibrationSummary {
  ParameterSpace start, calibrated;
  std::vector<CalibrationStageSummary> stages;
  std::vector<HistoryRow> history;
  int evaluations = 0;
  size_t dem_runs = 0;
  double wall_time_s = 0;
  // Runs an earlier process made and this one took from the journal
  // (--resume), and their summed wall time (core-s / threads per run).
  size_t resumed_dem_runs = 0;
  double resumed_run_time_s = 0;
  // Validation: every recorded test at the calibrated values.
  std::vector<TestFit> validation;
  bool peak_order_kept = true;
  std::vector<RobustnessRow> robustness;
  // The tests of the robustness check fitted by their curve averaged over
  // the calibration packing and the robustness packings: the model's
  // prediction without one packing's luck (the calibration packing alone
  // is what the optimiser tuned to, so it flatters the fit).
  std::vector<TestFit> packing_mean;
  size_t packing_mean_seeds = 0;
  bool packing_mean_order_kept = true;
  std::vector<TestFit> full_scale;
  size_t full_scale_particles = 0;
  // The bridge stage (bridged = false when it did not run).
  bool bridged = false;
  BridgeOutput bridge;
};

// Progress lines (no trailing newline); empty = silent.
using CalibrationLog = std::function<void(const std::string&)>;

// The recorded tests a stage fits (its kind's layer counts at its
// pressures); throws, naming the stage and the fix, when there are none.
LabData StageTests(const LabData& lab, const StageConfig& stage);

// For every sigma3, the simulated peaks rank the layer counts as the
// recorded peaks do.
bool PeakOrderKept(const std::vector<TestFit>& fits);

// One fitting stage (geogrid, clay, interface, validation): frees the
// stage's parameters of `space`, minimises the stage's objective from their
// current values, probes the noise floor, and fits the stage's tests at
// the best point.
struct FitStageInput {
  const CalibrationConfig* config = nullptr;
  const StageConfig* stage = nullptr;
  const LabData* lab = nullptr;
  const TensileTarget* tensile = nullptr;
  ParameterSpace space;          // the current point (nothing free)
  MicroParameters packing_clay;  // packings of every run (the start's clay)
  int history_offset = 0;        // evaluations of the stages before
};
struct FitStageOutput {
  ParameterSpace space;  // at the stage's best point, nothing free
  CalibrationStageSummary summary;
  std::vector<HistoryRow> history;  // every evaluation of the stage
  std::vector<TestFit> validation;  // kValidation: the fits (else empty)
  bool peak_order_kept = true;
};
FitStageOutput RunFitStage(const FitStageInput& in, ModelEvaluator& evaluator,
                           const CalibrationLog& log);

// The validation's reruns on other packings: peak spread per test and the
// fit of the packing-mean curves.
struct RobustnessOutput {
  std::vector<RobustnessRow> rows;
  std::vector<TestFit> packing_mean;  // empty when a run failed
  size_t packing_mean_seeds = 0;
  bool packing_mean_order_kept = true;
};
RobustnessOutput RunRobustness(const CalibrationConfig& config, const LabData& lab,
                               const ParameterSpace& space, const MicroParameters& packing_clay,
                               ModelEvaluator& evaluator, const CalibrationLog& log);

// The calibrated point at full scale on the configured tests.
struct FullScaleOutput {
  std::vector<TestFit> fits;
  size_t particles = 0;
  CalibrationStageSummary summary;
};
FullScaleOutput RunFullScale(const CalibrationConfig& config, const LabData& lab,
                             const ParameterSpace& space, const MicroParameters& packing_clay,
                             ModelEvaluator& evaluator, const CalibrationLog& log);

// Where the bridge looks for other valleys: the points the clay-kind stages
// of `before` evaluated (ok ones; the plain-soil curves, one objective), in
// `space`'s free coordinates, with their objectives (a point whose other
// parameters differ from the bridge's start is still a seed: it is
// descended at the cheap scale first). Another kind's objective is over
// other tests, so its points are not ranked with theirs.
std::vector<CheapSample> CheapSamples(const CalibrationConfig& config,
                                      const std::vector<std::string>& before,
                                      const std::vector<HistoryRow>& history,
                                      const ParameterSpace& space);

// The bridge from config.scale to config.target_scale on the stage's tests
// (all recorded by default), from `space` (the cheap calibration's point);
// `stages_before`: the stages that ran before it (their free lists are the
// bridge's when the stage lists none); `history`: their evaluated points
// (the clay-kind stages' are where the bridge looks for other valleys).
BridgeOutput RunBridge(const CalibrationConfig& config, const StageConfig& stage,
                       const std::vector<std::string>& stages_before,
                       const std::vector<HistoryRow>& history, const LabData& lab,
                       const ParameterSpace& space, const MicroParameters& packing_clay,
                       ModelEvaluator& evaluator, const CalibrationLog& log);

// Runs `stages` (empty = the configuration's list) in order, after checking
// every stage against the recordings. `stage_done` sees the summary after
// every stage (a caller writes its outputs there, so a partial calibration
// is visible too).
CalibrationSummary Calibrate(const CalibrationConfig& config, const LabData& lab,
                             const TensileTarget& tensile, const std::vector<std::string>& stages,
                             ModelEvaluator& evaluator, const CalibrationLog& log,
                             const std::function<void(const CalibrationSummary&)>& stage_done);

}  // namespace demcal
