// Minimises a least-squares objective of a noisy simulator over the unit
// box: an NLopt global or local derivative-free search, then a Ceres
// Levenberg-Marquardt polish on the residual vector with forward-difference
// Jacobians whose columns are evaluated as one batch (so they run in
// parallel). Points are always handed over in batches: the evaluator decides
// how to run them (the runs/ executor runs them on all cores).
#pragma once
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

namespace demcal {

struct PointEvaluation {
  bool ok = false;
  std::vector<double> residuals;  // weighted, dimensionless
  double objective = 0;           // sum of squared residuals
  std::string error;              // when !ok
};

// Evaluates every point (unit coordinates); result i belongs to point i.
using BatchEvaluator =
    std::function<std::vector<PointEvaluation>(const std::vector<std::vector<double>>&)>;

struct OptimizerOptions {
  // Global phase: none | crs2 (NLopt GN_CRS2_LM) | isres (GN_ISRES) |
  // mlsl (GN_MLSL_LDS with LN_BOBYQA) | direct (GN_DIRECT_L).
  std::string global = "crs2";
  int global_evaluations = 24;
  int population = 0;  // CRS2/ISRES population; 0 = 2 (n + 1)
  // Local phase: none | ceres (LM) | bobyqa (LN_BOBYQA) | sbplx (LN_SBPLX).
  std::string local = "ceres";
  int local_evaluations = 30;  // NLopt local budget (points)
  int ceres_iterations = 4;    // LM iterations
  // Forward-difference step in unit coordinates. The DEM response under
  // common random numbers is smooth only above a noise scale, so the step
  // is a few percent of the range, not sqrt(machine epsilon).
  double derivative_step = 0.03;
  double function_tolerance = 1e-3;  // relative objective change that stops LM
  // Stop as soon as the objective is below this (0 = never): a fit already
  // inside the data's tolerance is not worth more DEM runs.
  double target_objective = 0;
  uint64_t seed = 1;  // NLopt's random generator (CRS2, ISRES, MLSL)
  // Ceres: a Jacobian (row-major, residuals x free parameters, per unit
  // coordinate) used at every point instead of finite differences, when the
  // caller already has one (the diagnosis's fingerprints): each LM
  // iteration then costs one batch instead of n + 1. Empty = differences.
  std::vector<double> frozen_jacobian;
  // With a frozen Jacobian: a rank-one (Broyden) update from every trial
  // step, so a column taken as a secant from one point follows a curved
  // response (no extra runs). A short step's difference carries more of the
  // DEM's chaotic noise; the monotonic LM acceptance rejects what a bad
  // update proposes.
  bool broyden_updates = true;
  // Ceres's first trust-region radius (LM damping 1 / radius, relative to
  // the Jacobian's own diagonal): 1 is about half a Gauss-Newton step, for
  // noisy finite differences; a caller whose Jacobian it trusts (the
  // diagnosis's fingerprints) may start near the full step.
  double initial_trust_region_radius = 1.0;

  bool IsValid(std::string* error) const;
};

struct OptimizerTrace {
  int evaluation = 0;  // 1-based, over the whole minimisation
  std::string phase;   // start | global | local | jacobian
  std::vector<double> unit;
  double objective = 0;
  bool ok = false;
};

struct OptimizerSummary {
  std::vector<double> best_unit;
  double start_objective = 0, best_objective = 0;
  int evaluations = 0;
  std::vector<OptimizerTrace> history;
  std::string global_message, local_message;
  std::vector<double> best_residuals;
  // The last finite-difference Jacobian of the Ceres phase (row-major,
  // residuals x free parameters, per unit coordinate, of the evaluator's
  // weighted residuals) and the point it was taken at: the fit's own
  // linearisation, for standard errors. Empty with a frozen Jacobian or
  // without a Ceres phase.
  std::vector<double> jacobian, jacobian_unit;
};

// Forward-difference Jacobian of the evaluator's residuals at x (whose
// residuals are r0), step h in unit coordinates (backward where x + h passes
// the upper bound 1), as one batch: row-major, residuals x coordinates.
// Empty if a point failed or returned another number of residuals. The
// Ceres phase takes its Jacobians this way.
std::vector<double> ForwardDifferenceJacobian(const BatchEvaluator& evaluate,
                                              const std::vector<double>& x,
                                              const std::vector<double>& r0, double h);

// `on_point` sees every evaluated point with the best objective so far.
OptimizerSummary Minimize(const BatchEvaluator& evaluate, const std::vector<double>& start_unit,
                          const OptimizerOptions& options,
                          const std::function<void(const OptimizerTrace&, double)>& on_point = {});

}  // namespace demcal
