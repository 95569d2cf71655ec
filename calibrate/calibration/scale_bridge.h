// The scale bridge: parameters found at a cheap particle scale carried to a
// target scale with few target-scale runs (docs/calibration.md, "The
// scale bridge", argues the method against the alternatives).
//
// Levenberg-Marquardt on the *target* residuals with the *cheap* model's
// Jacobian (central differences at the cheap scale, many cheap runs), kept
// up to date by Broyden updates from the target steps whose change is above
// the noise. The noise is measured, not assumed: the start point runs at
// the target scale on a second packing, and the difference of the two
// residual vectors, test by test, is the noise sample that decides whether
// a step is progress (a decrease smaller than the objective's noise s.d. is
// not) and that sizes the parameter intervals (a cluster-robust sandwich
// with the tests as independent clusters, Student t on Satterthwaite's
// degrees of freedom). Two guards against the linearisation's blind spots:
// a parameter the cheap Jacobian does not see where the bridge starts (a
// bond strength no bond reaches: a plateau) is probed across its range at
// the cheap scale with the others refitted, and a better valley found there
// is checked with one target evaluation and taken (or, if it fits as well
// within the noise, kept as an alternative that the intervals cover); and a
// stop for "the linear model predicts less than the noise" above the noise
// floor first recomputes the cheap Jacobian where the bridge stands. A
// third guard for a cheap scale that ranks the valleys wrongly (measured in
// studies/bridge_known_answer.md: the truth's valley second at scale 3,
// first at 1.5): other valleys of the cheap calibration's samples are
// descended at the cheap scale and ranked at the target scale by what the
// linear model promises there, so the target scale, not the cheap one,
// picks the valley; those not taken stay as alternatives the intervals
// cover when the noise cannot tell them from the best. Pure
// numerics behind two callbacks: the calibration
// stage (calibration_stages.cpp) puts the DEM behind them, a test puts an
// analytic model.
#pragma once
#include <functional>
#include <string>
#include <vector>

#include "calibrate/optimizer.h"

namespace demcal {

struct ScaleBridgeOptions {
  // Target-scale evaluations at most, the two of the start included (each
  // evaluation is one run per recorded test).
  int max_target_evaluations = 5;
  // Central-difference step of the cheap Jacobian in unit coordinates:
  // large, because the cheap scale's packing noise is large.
  double jacobian_step = 0.1;
  // First trust-region radius (Euclidean, unit coordinates) and the one
  // below which the bridge stops.
  double initial_radius = 0.25;
  double min_radius = 0.02;
  // A step counts as progress when the objective falls by more than this
  // many noise s.d. of the difference of two evaluations.
  double progress_z = 1.0;
  bool broyden_updates = true;
  // The valley probe: each parameter whose cheap Jacobian column moves the
  // residuals by less than the replicate's noise over half its range is
  // run at this many values spread over its range at the cheap scale, the
  // others refitted on the linear model (0: no probe).
  int probe_points = 5;
  // Valleys ranked at the target scale: the start's and up to valleys - 1
  // others from the cheap samples (1: the start's alone). A sample is
  // another valley's when it lies farther than valley_separation (unit
  // coordinates, Euclidean) from the start and from every valley taken;
  // it is descended valley_descent_steps trust-region steps at the cheap
  // scale first. At most half the target evaluations left after the start
  // go to ranking them, and at least one is always left for a step.
  int valleys = 3;
  double valley_separation = 0.3;
  int valley_descent_steps = 3;
  double interval_level = 0.95;
  // A parameter whose interval spans more than this fraction of its range
  // (unit coordinates) is reported as not determined by the recordings.
  double undetermined_fraction = 0.5;

  bool IsValid(std::string* error) const;
};

// One target-scale evaluation: the point and which packing (0 = the
// calibration's, 1 = the replicate that measures the noise).
struct TargetPoint {
  std::vector<double> unit;
  int replica = 0;
};
using TargetEvaluator =
    std::function<std::vector<PointEvaluation>(const std::vector<TargetPoint>&)>;

// A point the cheap calibration evaluated (its global search's samples):
// where other valleys may be.
struct CheapSample {
  std::vector<double> unit;
  double objective = 0;
};

struct ScaleBridgeProblem {
  BatchEvaluator cheap;    // residuals at the cheap scale
  TargetEvaluator target;  // residuals at the target scale
  // Residuals per recorded test, in order (they sum to the residual count):
  // a test's residuals share one specimen's noise, tests are independent.
  std::vector<size_t> blocks;
  std::vector<double> start_unit;          // the cheap calibration's optimum
  std::vector<CheapSample> cheap_samples;  // optional: other valleys' seeds
  // From the replicate difference (two evaluations' packings) to the noise
  // of the residuals (the model's packing minus the recording's): 1 when an
  // evaluation is one packing and the recording scatters as one does;
  // sqrt((k + 1) / 2) when an evaluation is the mean of k packings (the
  // difference then carries 2/k of one packing's variance, the residual
  // 1/k + 1).
  double noise_scale = 1;
};

struct BridgeIteration {
  int target_evaluation = 0;  // 1-based
  std::vector<double> unit;
  double objective = 0, predicted = 0;  // evaluated, and the linear model's
  double radius = 0;
  bool accepted = false, broyden = false;
  // "start", "replicate packing", "other cheap valley", "progress",
  // "within the noise", "worse", "probed valley, ...", "other valley (probe)"
  std::string note;
};

struct BridgeParameterInterval {
  double unit = 0, low_unit = 0, high_unit = 0, se_unit = 0;
  double dof = 0;  // Satterthwaite's degrees of freedom of the variance
  bool determined = true;
  // The interval was widened to cover another valley that fits as well
  // within the noise (a target-scale evaluation the recordings cannot tell
  // from the best).
  bool covers_other_valley = false;
};

// Another valley than the best (from the valley probe, a cheap valley not
// taken, or where the bridge was before it jumped): its objective as
// evaluated at the target scale, and its bottom and objective there after
// the parameters are refitted on the linear model (a probe point or a
// cheap valley's bottom is not the target's bottom of that valley).
struct BridgeAlternative {
  std::vector<double> unit;  // the bottom
  double objective = 0, refitted_objective = 0;
  bool within_noise = false;  // the noise cannot tell it from the best
};

struct ScaleBridgeSummary {
  std::vector<double> best_unit;
  std::vector<double> start_residuals, best_residuals;  // target scale
  std::vector<double> cheap_start_residuals;            // cheap scale, at the start
  double objective_start = 0, objective_best = 0, cheap_objective_start = 0;
  // s.d. of the objective at the best point under the measured noise, and
  // of the difference of two evaluations (the progress threshold's unit).
  double objective_noise_sd = 0;
  // Expected objective of a model that is right up to the noise (the sum of
  // the squared replicate differences), and the inflation the intervals
  // carry when the best objective is above it.
  double noise_objective = 0, misfit_inflation = 1;
  // How far the best objective lies above the noise floor, in its noise
  // s.d.: beyond ~2 the fit is worse than the noise explains, and the
  // intervals are conditional on the valley the bridge ended in.
  double floor_excess_sd = 0;
  // replicate - path at the start, or at the best when that is another
  // valley's and a target evaluation was left to measure it there
  std::vector<double> noise_difference;
  bool noise_at_best = false;
  std::vector<double> jacobian;  // final, row-major residuals x free
  std::vector<BridgeParameterInterval> intervals;
  std::vector<BridgeIteration> iterations;
  std::vector<BridgeAlternative> alternatives;
  // Parameters the valley probe ran (indices of the free ones), and how
  // often the cheap Jacobian was computed (the start's included).
  std::vector<size_t> probed;
  // The cheap valleys descended and ranked (their bottoms at the cheap
  // scale) and which of them the bridge went on from (-1: the start's).
  std::vector<std::vector<double>> cheap_valleys;
  int chosen_valley = -1;
  // How often the bridge went on in a waiting valley (a cheap valley not
  // taken, or the start's) after the one it was in was exhausted.
  int valleys_explored = 0;
  int jacobians = 0;
  int target_evaluations = 0, cheap_evaluations = 0;
  std::string message;  // why it stopped
};

// Progress: each target evaluation as it lands.
using BridgeProgress = std::function<void(const BridgeIteration&)>;

ScaleBridgeSummary BridgeScales(const ScaleBridgeProblem& problem,
                                const ScaleBridgeOptions& options,
                                const BridgeProgress& progress = {});

// The interval of each free parameter at `unit` from a Jacobian (row-major,
// residuals x free), the per-test noise sample `difference` (replicate -
// path, whose covariance is taken to be that of residual noise: the model's
// packing and the recording's, equal) and the residuals there. Exposed for
// the tests.
std::vector<BridgeParameterInterval> BridgeIntervals(const std::vector<double>& unit,
                                                     const std::vector<double>& jacobian,
                                                     const std::vector<double>& residuals,
                                                     const std::vector<double>& difference,
                                                     const std::vector<size_t>& blocks,
                                                     const ScaleBridgeOptions& options,
                                                     double* misfit_inflation = nullptr);

}  // namespace demcal
