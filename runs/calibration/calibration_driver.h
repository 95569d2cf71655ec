// `demcal calibrate`: runs the configured stages in order (geogrid ->
// clay -> interface -> validation [-> fullscale]), each freeing its
// parameters and minimising its objective through calibrate/'s optimisers,
// every DEM run going through the shared executor and the calibration
// journal. Writes calibrated.toml, summary.json, history.csv and report.md
// (with figures) after every stage, so a partial run is visible too.
#pragma once
#include <string>
#include <vector>

#include "objectives/curve_objective.h"
#include "objectives/lab_data.h"
#include "runs/calibration/calibration_config.h"
#include "runs/calibration/calibration_runs.h"

namespace demcal {

struct CalibrationRunOptions {
  std::string out_dir = "results/calibrate";
  bool resume = false;
  bool retry_failed = false;        // with resume: rerun the journal's failed runs
  std::string cache_dir;            // packings; "" = DefaultCacheDir()
  int workers = 0;                  // 0 = all cores
  bool quiet = false;               // no progress lines
  bool report = true;               // figures and report.md
  std::vector<std::string> stages;  // empty = the configuration's list
  std::string data_identity;        // lab + tensile text: part of the journal hash
};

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
};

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
};

CalibrationSummary RunCalibration(const CalibrationConfig& config, const LabData& lab,
                                  const TensileTarget& tensile,
                                  const CalibrationRunOptions& options);

// The ParamsFile of the space's current values.
ParamsFile ParamsFromSpace(const ParameterSpace& space);
// The effects of the space: every effect.NAME.PARAM away from its neutral
// value, grouped per effect.
std::vector<EffectRequest> EffectsFromSpace(const ParameterSpace& space);
// Sets every parameter of `space` from a ParamsFile (start values).
void SpaceFromParams(const ParamsFile& params, ParameterSpace* space);

}  // namespace demcal
