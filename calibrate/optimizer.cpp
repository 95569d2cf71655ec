#include "optimizer.h"

#include <ceres/ceres.h>
#include <nlopt.h>

#include <algorithm>
#include <cmath>
#include <exception>
#include <limits>
#include <stdexcept>
#include <string>
#include <utility>

namespace demcal {

bool OptimizerOptions::IsValid(std::string* error) const {
  auto fail = [&](const std::string& m) {
    if (error) *error = m;
    return false;
  };
  const std::vector<std::string> globals = {"none", "crs2", "isres", "mlsl", "direct"};
  const std::vector<std::string> locals = {"none", "ceres", "bobyqa", "sbplx"};
  if (std::find(globals.begin(), globals.end(), global) == globals.end())
    return fail("unknown global method '" + global + "'; use none, crs2, isres, mlsl or direct");
  if (std::find(locals.begin(), locals.end(), local) == locals.end())
    return fail("unknown local method '" + local + "'; use none, ceres, bobyqa or sbplx");
  if (global != "none" && global_evaluations < 2)
    return fail("global_evaluations must be at least 2 (or set global = \"none\")");
  if (local != "none" && local != "ceres" && local_evaluations < 2)
    return fail("local_evaluations must be at least 2");
  if (local == "ceres" && ceres_iterations < 1) return fail("ceres_iterations must be at least 1");
  if (!(derivative_step > 0 && derivative_step <= 0.25))
    return fail("derivative_step must be in (0, 0.25] (unit coordinates of the search range)");
  if (!(function_tolerance > 0)) return fail("function_tolerance must be positive");
  if (!(initial_trust_region_radius > 0))
    return fail("initial_trust_region_radius must be positive");
  if (population < 0) return fail("population must be 0 (automatic) or positive");
  if (!(target_objective >= 0)) return fail("target_objective must be 0 (off) or positive");
  return true;
}

namespace {

// Bookkeeping shared by all phases: every evaluated point, the best one.
class Recorder {
 public:
  Recorder(const BatchEvaluator& e, const std::function<void(const OptimizerTrace&, double)>& cb)
      : evaluate_(e), callback_(cb) {}

  std::vector<PointEvaluation> Evaluate(const std::vector<std::vector<double>>& pts,
                                        const std::string& phase) {
    std::vector<PointEvaluation> r = evaluate_(pts);
    if (r.size() != pts.size()) throw std::logic_error("evaluator returned a wrong batch size");
    for (size_t i = 0; i < pts.size(); ++i) {
      OptimizerTrace t;
      t.evaluation = ++summary.evaluations;
      t.phase = phase;
      t.unit = pts[i];
      t.ok = r[i].ok && std::isfinite(r[i].objective);
      t.objective = t.ok ? r[i].objective : NAN;
      if (t.ok && (!has_best_ || t.objective < summary.best_objective)) {
        has_best_ = true;
        summary.best_unit = pts[i];
        summary.best_objective = t.objective;
        summary.best_residuals = r[i].residuals;
      }
      if (t.ok) worst_ = std::max(worst_, t.objective);
      summary.history.push_back(t);
      if (callback_) callback_(t, has_best_ ? summary.best_objective : NAN);
    }
    return r;
  }
  // A finite stand-in for failed points so derivative-free methods move away.
  double Penalty() const { return 10 * std::max(1.0, worst_); }

  OptimizerSummary summary;

 private:
  const BatchEvaluator& evaluate_;
  const std::function<void(const OptimizerTrace&, double)>& callback_;
  double worst_ = 0;
  bool has_best_ = false;
};

struct NloptContext {
  Recorder* rec;
  std::string phase;
  std::exception_ptr error;
  nlopt_opt opt;
};

double NloptObjective(unsigned n, const double* x, double*, void* data) {
  auto* c = static_cast<NloptContext*>(data);
  try {
    const auto r = c->rec->Evaluate({std::vector<double>(x, x + n)}, c->phase);
    return r[0].ok && std::isfinite(r[0].objective) ? r[0].objective : c->rec->Penalty();
  } catch (...) {
    c->error = std::current_exception();
    nlopt_force_stop(c->opt);
    return 0;
  }
}

std::string NloptPhase(Recorder* rec, nlopt_algorithm alg, const std::vector<double>& start,
                       int maxeval, int population, uint64_t seed, double target,
                       const std::string& phase) {
  const unsigned n = static_cast<unsigned>(start.size());
  nlopt_opt opt = nlopt_create(alg, n);
  nlopt_opt local = nullptr;
  NloptContext ctx{rec, phase, nullptr, opt};
  nlopt_set_lower_bounds1(opt, 0.0);
  nlopt_set_upper_bounds1(opt, 1.0);
  nlopt_set_min_objective(opt, NloptObjective, &ctx);
  nlopt_set_maxeval(opt, maxeval);
  if (target > 0) nlopt_set_stopval(opt, target);
  nlopt_srand(seed);  // CRS2, ISRES and MLSL draw from NLopt's generator
  if (alg == NLOPT_GN_CRS2_LM || alg == NLOPT_GN_ISRES)
    nlopt_set_population(opt, population > 0 ? population : 2 * (n + 1));
  if (alg == NLOPT_GN_MLSL_LDS) {
    local = nlopt_create(NLOPT_LN_BOBYQA, n);
    nlopt_set_ftol_rel(local, 1e-3);
    nlopt_set_maxeval(local, std::max(2 * static_cast<int>(n) + 2, maxeval / 3));
    nlopt_set_local_optimizer(opt, local);
  }
  if (alg == NLOPT_LN_BOBYQA || alg == NLOPT_LN_SBPLX) {
    nlopt_set_ftol_rel(opt, 1e-3);
    nlopt_set_initial_step1(opt, 0.1);
  }
  std::vector<double> x = start;
  double f = 0;
  const nlopt_result res = nlopt_optimize(opt, x.data(), &f);
  nlopt_destroy(opt);
  if (local) nlopt_destroy(local);
  if (ctx.error) std::rethrow_exception(ctx.error);
  return std::string(nlopt_algorithm_name(alg)) + ": " + nlopt_result_to_string(res);
}

// The residual vector as one Ceres block; the Jacobian's columns are one
// batch of forward-difference points.
class BatchCost : public ceres::CostFunction {
 public:
  BatchCost(Recorder* rec, int n, int m, double h, std::vector<double> frozen, bool broyden)
      : rec_(rec), n_(n), h_(h), frozen_(std::move(frozen)), broyden_(broyden) {
    set_num_residuals(m);
    mutable_parameter_block_sizes()->push_back(n);
  }
  // Ceres asks for the Jacobian together with the residuals at each
  // candidate point. A candidate whose cost is not below the accepted cost
  // is always rejected (monotonic steps), so its Jacobian is never used:
  // the previous one is returned instead of running n more DEM batches.
  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override {
    const std::vector<double> x(parameters[0], parameters[0] + n_);
    const bool jac = jacobians && jacobians[0];
    const auto r0 = rec_->Evaluate({x}, jac ? "jacobian" : "local");
    const int m = num_residuals();
    if (!r0[0].ok || static_cast<int>(r0[0].residuals.size()) != m) return false;
    std::copy(r0[0].residuals.begin(), r0[0].residuals.end(), residuals);
    if (!frozen_.empty()) {
      if (broyden_) BroydenUpdate(x, r0[0].residuals, jac);
      if (jac) std::copy(frozen_.begin(), frozen_.end(), jacobians[0]);
      return true;
    }
    if (!jac) return true;
    if (!last_jacobian_.empty() && !(r0[0].objective < accepted_objective_)) {
      std::copy(last_jacobian_.begin(), last_jacobian_.end(), jacobians[0]);
      return true;
    }
    last_jacobian_ = ForwardDifferenceJacobian(
        [this](const std::vector<std::vector<double>>& pts) {
          return rec_->Evaluate(pts, "jacobian");
        },
        x, r0[0].residuals, h_);
    if (last_jacobian_.empty()) return false;
    accepted_objective_ = r0[0].objective;
    rec_->summary.jacobian = last_jacobian_;
    rec_->summary.jacobian_unit = x;
    std::copy(last_jacobian_.begin(), last_jacobian_.end(), jacobians[0]);
    return true;
  }

 private:
  // J += (dr - J dx) dx^T / |dx|^2 for the step dx from the current point
  // (the last one Ceres asked a Jacobian at) to x; each point once.
  void BroydenUpdate(const std::vector<double>& x, const std::vector<double>& r,
                     bool is_current) const {
    if (!anchor_x_.empty() && x != anchor_x_ && x != last_update_x_) {
      double dx2 = 0;
      for (int j = 0; j < n_; ++j) dx2 += (x[j] - anchor_x_[j]) * (x[j] - anchor_x_[j]);
      if (dx2 > 0) {
        const int m = num_residuals();
        for (int i = 0; i < m; ++i) {
          double pred = 0;
          for (int j = 0; j < n_; ++j) pred += frozen_[i * n_ + j] * (x[j] - anchor_x_[j]);
          const double c = (r[i] - anchor_r_[i] - pred) / dx2;
          for (int j = 0; j < n_; ++j) frozen_[i * n_ + j] += c * (x[j] - anchor_x_[j]);
        }
        last_update_x_ = x;
      }
    }
    if (is_current) {
      anchor_x_ = x;
      anchor_r_ = r;
    }
  }

  Recorder* rec_;
  int n_;
  double h_;
  mutable std::vector<double> frozen_;
  bool broyden_;
  mutable std::vector<double> anchor_x_, anchor_r_, last_update_x_;
  mutable std::vector<double> last_jacobian_;
  mutable double accepted_objective_ = INFINITY;
};

std::string CeresPhase(Recorder* rec, const OptimizerOptions& o) {
  std::vector<double> x = rec->summary.best_unit;
  const int n = static_cast<int>(x.size());
  const int m = static_cast<int>(rec->summary.best_residuals.size());
  ceres::Problem problem;
  if (!o.frozen_jacobian.empty() && o.frozen_jacobian.size() != static_cast<size_t>(n) * m)
    throw std::invalid_argument("frozen_jacobian has " + std::to_string(o.frozen_jacobian.size()) +
                                " entries; the problem needs " + std::to_string(n * m));
  problem.AddResidualBlock(
      new BatchCost(rec, n, m, o.derivative_step, o.frozen_jacobian, o.broyden_updates), nullptr,
      x.data());
  for (int j = 0; j < n; ++j) {
    problem.SetParameterLowerBound(x.data(), j, 0.0);
    problem.SetParameterUpperBound(x.data(), j, 1.0);
  }
  ceres::Solver::Options so;
  so.minimizer_type = ceres::TRUST_REGION;
  so.trust_region_strategy_type = ceres::LEVENBERG_MARQUARDT;
  so.linear_solver_type = ceres::DENSE_QR;
  so.max_num_iterations = o.ceres_iterations;
  so.function_tolerance = o.function_tolerance;
  so.parameter_tolerance = 1e-4;
  so.gradient_tolerance = 1e-8;
  // By default a modest first radius: noisy Jacobians make a full
  // Gauss-Newton jump across the box more often wrong than right.
  so.initial_trust_region_radius = o.initial_trust_region_radius;
  // With a frozen Jacobian, the projected line search Ceres runs on a
  // bounded problem tests sufficient decrease against that Jacobian's
  // gradient, not the objective's, so it backtracks often, and each trial is
  // a DEM batch; without it an iteration is one trial step, accepted or not.
  if (!o.frozen_jacobian.empty()) so.max_num_line_search_step_size_iterations = 0;
  so.use_nonmonotonic_steps = false;  // BatchCost relies on monotonic acceptance
  so.num_threads = 1;                 // the parallelism is in the batch evaluator
  so.logging_type = ceres::SILENT;
  so.minimizer_progress_to_stdout = false;
  ceres::Solver::Summary summary;
  ceres::Solve(so, &problem, &summary);
  return "ceres LM: " + std::to_string(summary.iterations.size() - 1) + " iterations, " +
         ceres::TerminationTypeToString(summary.termination_type) + " (" + summary.message + ")";
}

}  // namespace

std::vector<double> ForwardDifferenceJacobian(const BatchEvaluator& evaluate,
                                              const std::vector<double>& x,
                                              const std::vector<double>& r0, double h) {
  const size_t n = x.size(), m = r0.size();
  std::vector<std::vector<double>> pts;
  std::vector<double> step(n, h);
  for (size_t j = 0; j < n; ++j) {
    std::vector<double> p = x;
    if (p[j] + h > 1.0) step[j] = -h;  // backward at the upper bound
    p[j] += step[j];
    pts.push_back(p);
  }
  const auto r = evaluate(pts);
  std::vector<double> jac(m * n, 0.0);
  for (size_t j = 0; j < n; ++j) {
    if (!r[j].ok || r[j].residuals.size() != m) return {};
    for (size_t i = 0; i < m; ++i) jac[i * n + j] = (r[j].residuals[i] - r0[i]) / step[j];
  }
  return jac;
}

OptimizerSummary Minimize(const BatchEvaluator& evaluate, const std::vector<double>& start,
                          const OptimizerOptions& o,
                          const std::function<void(const OptimizerTrace&, double)>& on_point) {
  std::string err;
  if (!o.IsValid(&err)) throw std::invalid_argument("optimizer options: " + err);
  Recorder rec(evaluate, on_point);
  const auto r0 = rec.Evaluate({start}, "start");
  rec.summary.start_objective = r0[0].ok ? r0[0].objective : NAN;
  if (start.empty()) return rec.summary;  // nothing free: the start is the answer
  const bool reached = o.target_objective > 0 && r0[0].ok && r0[0].objective <= o.target_objective;
  if (o.global != "none" && !reached) {
    const nlopt_algorithm alg = o.global == "crs2"    ? NLOPT_GN_CRS2_LM
                                : o.global == "isres" ? NLOPT_GN_ISRES
                                : o.global == "mlsl"  ? NLOPT_GN_MLSL_LDS
                                                      : NLOPT_GN_DIRECT_L;
    rec.summary.global_message = NloptPhase(&rec, alg, start, o.global_evaluations, o.population,
                                            o.seed, o.target_objective, "global");
  }
  if (rec.summary.best_unit.empty())
    throw std::runtime_error("no evaluated point succeeded (first error: " + r0[0].error + ")");
  if (o.target_objective > 0 && rec.summary.best_objective <= o.target_objective) {
    rec.summary.local_message = "target objective reached; no polish";
  } else if (o.local == "ceres") {
    rec.summary.local_message = CeresPhase(&rec, o);
  } else if (o.local != "none") {
    rec.summary.local_message = NloptPhase(
        &rec, o.local == "bobyqa" ? NLOPT_LN_BOBYQA : NLOPT_LN_SBPLX, rec.summary.best_unit,
        o.local_evaluations, 0, o.seed, o.target_objective, "local");
  }
  return rec.summary;
}

}  // namespace demcal
