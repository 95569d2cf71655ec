// The 95% interval of one parameter of a model step's refit (a refitted
// effect's strength, or a free parameter at the calibrated point) from its
// profile on the model (profile_interval.h is the statistic; this runs the
// points): a coarse profile over the parameter's range, each point run with
// the other free parameters moved to first order and held (the lower
// objective kept), the others refitted at the excluded points next to the
// interval's ends, and the bracket refined over up to four passes
// (docs/diagnosis.md, "Honest intervals by default" and "A response that
// saturates, past its rise"). Every run goes through the diagnosis'
// ResidualEvaluator.
#pragma once
#include <Eigen/Dense>
#include <cmath>
#include <optional>
#include <string>
#include <vector>

#include "calibrate/diagnosis/diagnosis_steps.h"

namespace demcal {

// What is profiled: a refit's end and the Jacobian of its free parameters.
struct ProfileRequest {
  std::string name;               // the free parameter of `fit` profiled
  ParameterSpace fit;             // the refit's space (its free values at the end)
  std::vector<double> best_unit;  // the refit's end, unit coordinates
  Evaluated best;                 // its runs there
  double best_objective = 0;      // whitened
  // Whitened, per unit coordinate, a column per free parameter of `fit`
  // (the frozen Jacobian the refit used).
  Eigen::MatrixXd jacobian;
  // The null refit's whitened residuals, the profile's point at the neutral
  // value (empty: that point is run too).
  Eigen::VectorXd null_r;
  // The parameter's own upper bound when the profiled range stops short of
  // it (an effect's model range is capped at typical / free_step,
  // ModelSpace): an interval open at the range's top is reported up to it,
  // since nothing the profile ran excludes the strengths above.
  double admissible_hi = -HUGE_VAL;
  // The chaos probe's rms difference between two runs a 1e-9 move apart
  // (Fingerprints::chaos_rms_kpa; 0: not measured, a smooth model): it
  // sets how far the profile's direction is averaged
  // (ProfileIntervalOptions::run_divergence).
  double run_chaos_kpa = 0;
  // Whether to look for a better point than the refit's (ProfileResult).
  bool want_better = false;
};

// A profile run point to take instead of the refit's end.
struct ProfileBetter {
  std::vector<double> unit;  // all free parameters of the request's fit
  double objective = 0;
  Evaluated eval;
};

struct ProfileResult {
  ProfiledInterval interval;
  // With want_better: the profile's run point inside the interval of the
  // lowest objective when that is lower than the refit's own (a refit
  // stopped short along a curved valley, which the profile's refits then
  // followed), or in any case when the refit's own value is outside the
  // interval, so that the step's estimate is inside its interval.
  std::optional<ProfileBetter> better;
};

// Uses options.profile_points (0: no profile, said in the interval's
// method), profile_refits, interval_level and packing_seeds.
ProfileResult ProfileParameter(const ProfileRequest& request, const NoiseModel& noise,
                               const DiagnosisOptions& options, ResidualEvaluator& evaluator,
                               const DiagnosisLog& log);

}  // namespace demcal
