#include <fmt/format.h>
#include <gsl/gsl_cdf.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <functional>
#include <map>
#include <set>
#include <stdexcept>

#include "calibrate/diagnosis/diagnosis_steps.h"
#include "calibrate/omitted_effect_score.h"
#include "calibrate/optimizer.h"
#include "calibrate/profile_interval.h"
#include "objectives/number_text.h"

namespace demcal {

namespace {

std::string G(double v) { return fmt::format("{:.3g}", v); }

// The model step's working state over its refits: the exact unit
// coordinates of the current point and the finite-difference Jacobian
// columns taken so far for linearised fingerprints.
class ModelStepper {
 public:
  ModelStepper(const DiagnosisProblem& problem, const LocateResult& located_in,
               const Fingerprints& fingerprints, ResidualEvaluator& evaluator,
               const DiagnosisLog& log, bool flagged)
      : flagged_(flagged),
        pr(problem),
        located(located_in),
        fp(fingerprints),
        o(problem.options),
        evaluator_(evaluator),
        log_(log) {
    state.unit = problem.unit;
  }

  size_t CandidateIndex(const std::string& name) const {
    for (size_t c = 0; c < pr.candidates.size(); ++c)
      if (pr.candidates[c]->name == name) return c;
    throw std::logic_error("unknown candidate " + name);
  }

  // The Jacobian column of candidate c in a refit: its fingerprint, except
  // that a linearised one is replaced by a finite difference at the same
  // step (one batch, on the fingerprint seed, the first time): the
  // linearisation has the response's shape, which is all the score test
  // needs, but not its size at a typical strength, where the confinement it
  // changes feeds back into the dilation (docs/diagnosis.md).
  Eigen::VectorXd RefitColumn(size_t c) {
    if (fp.linearised.at(c).size() == 0) return fp.response.at(c);
    auto it = state.refit_column.find(c);
    if (it == state.refit_column.end()) {
      const Evaluated e = evaluator_.Evaluate({fp.step_point.at(c)}, {o.noise_seeds.front()})[0];
      Log("model: finite-difference Jacobian column of " + pr.candidates[c]->name +
          (e.ok ? "" : " failed (" + e.error + "); using its linearised fingerprint"));
      it =
          state.refit_column
              .emplace(c, e.ok ? Eigen::VectorXd(e.r - located.fingerprint_base_r) : fp.response[c])
              .first;
    }
    return it->second;
  }

  // The Jacobian of step 2 (free parameters and fingerprints, per unit
  // coordinate, whitened) for the free parameters of `ms`.
  Eigen::MatrixXd WhitenedJacobian(const ParameterSpace& ms) {
    const auto names = ms.FreeNames();
    Eigen::MatrixXd J(fp.free_jacobian.rows(), static_cast<Eigen::Index>(names.size()));
    for (size_t j = 0; j < names.size(); ++j) {
      const auto fit = std::find(pr.free.begin(), pr.free.end(), names[j]);
      if (fit != pr.free.end()) {
        J.col(j) = fp.free_jacobian.col(fit - pr.free.begin());
      } else if (const auto ex = state.extra_column.find(names[j]);
                 ex != state.extra_column.end()) {
        J.col(j) = ex->second;
      } else {
        size_t c = 0;
        while (c < pr.candidates.size() &&
               names[j] != "effect." + pr.candidates[c]->name + "." +
                               pr.candidates[c]->parameters.front().name)
          ++c;
        J.col(j) = RefitColumn(c) / fp.unit_step.at(c);  // per unit coordinate
        // A widened range: a unit coordinate spans more of the strength.
        const CalibrationParameter* in_ms = ms.Find(names[j]);
        const EffectParameter& q = pr.candidates[c]->parameters.front();
        const double usual = std::min(q.upper, q.neutral + q.typical / o.free_step) - q.neutral;
        if (in_ms->upper - in_ms->lower != usual) J.col(j) *= (in_ms->upper - in_ms->lower) / usual;
      }
    }
    return located.noise.weight.asDiagonal() * J;
  }

  // One Ceres refit of `ms`'s free parameters from the current point.
  struct Refitted {
    OptimizerSummary summary;
    ParameterSpace fit;
    Evaluated best;
    // The polish's finite-difference Jacobian at `best` (whitened, per unit
    // coordinate); empty without a polish or when its last one was taken
    // elsewhere.
    Eigen::MatrixXd jacobian;
  };
  Refitted Refit(const ParameterSpace& ms) { return Refit(ms, state.unit); }
  // From unit coordinates `start` (a name missing from it starts at 0, the
  // neutral value of an effect).
  Refitted Refit(const ParameterSpace& ms, const std::map<std::string, double>& start) {
    OptimizerOptions oo;
    oo.global = "none";
    oo.local = "ceres";
    oo.ceres_iterations = o.ceres_iterations;
    oo.derivative_step = o.free_step;
    // Start near the Gauss-Newton step: the Jacobian is the fingerprints
    // the score test already relied on, and the default radius (half a step)
    // left a concealed effect's refit at half its strength in three
    // iterations (docs/diagnosis.md).
    oo.initial_trust_region_radius = 1e3;
    {
      const Eigen::MatrixXd Jw = WhitenedJacobian(ms);
      oo.frozen_jacobian.resize(Jw.size());
      for (Eigen::Index i = 0; i < Jw.rows(); ++i)
        for (Eigen::Index j = 0; j < Jw.cols(); ++j)
          oo.frozen_jacobian[i * Jw.cols() + j] = Jw(i, j);
    }
    const Eigen::VectorXd w = located.noise.weight;
    std::map<std::string, Evaluated> seen;
    auto evaluate = [&](const std::vector<std::vector<double>>& us) {
      std::vector<ParameterSpace> pts;
      for (const auto& u : us) {
        ParameterSpace p = ms;
        p.SetFreeValues(p.FromUnit(u));
        pts.push_back(p);
      }
      const auto ev = evaluator_.Evaluate(pts, o.packing_seeds);
      std::vector<PointEvaluation> out(us.size());
      for (size_t i = 0; i < us.size(); ++i) {
        out[i].ok = ev[i].ok;
        out[i].error = ev[i].error;
        if (!ev[i].ok) continue;
        const Eigen::VectorXd rw = ev[i].r.cwiseProduct(w);
        out[i].residuals.assign(rw.data(), rw.data() + rw.size());
        out[i].objective = rw.squaredNorm();
        std::string key;
        for (double v : us[i]) key += ExactNumber(v) + ",";
        seen[key] = ev[i];
      }
      return out;
    };
    Refitted out{Minimize(evaluate, UnitStart(ms, start), oo), ms, {}, {}};
    if (o.polish_iterations > 0) {
      OptimizerOptions po = oo;
      po.frozen_jacobian.clear();
      po.ceres_iterations = o.polish_iterations;
      po.initial_trust_region_radius = 1.0;  // differences of a chaotic response
      const OptimizerSummary p = Minimize(evaluate, out.summary.best_unit, po);
      Log("model: polish (" + std::to_string(p.evaluations) + " points, " + p.local_message +
          "): objective " + G(out.summary.best_objective) + " -> " + G(p.best_objective));
      out.summary.evaluations += p.evaluations;
      out.summary.local_message += "; polish: " + p.local_message;
      if (p.best_objective < out.summary.best_objective) {
        out.summary.best_unit = p.best_unit;
        out.summary.best_objective = p.best_objective;
        out.summary.best_residuals = p.best_residuals;
      }
      const auto& x = out.summary.best_unit;
      std::vector<double> jac = p.jacobian;
      if (jac.empty() || p.jacobian_unit != x) {
        // The polish's last Jacobian is not at the best point (that was one
        // of its difference points, or it took none): one batch of forward
        // differences there, as the polish takes them.
        jac =
            ForwardDifferenceJacobian(evaluate, x, out.summary.best_residuals, po.derivative_step);
        out.summary.evaluations += static_cast<int>(x.size());
      }
      if (!jac.empty()) {
        const auto n = static_cast<Eigen::Index>(x.size());
        out.jacobian = Eigen::Map<
            const Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>(
            jac.data(), static_cast<Eigen::Index>(jac.size()) / n, n);
      }
    }
    out.fit.SetFreeValues(out.fit.FromUnit(out.summary.best_unit));
    std::string key;
    for (double v : out.summary.best_unit) key += ExactNumber(v) + ",";
    out.best = seen.at(key);
    return out;
  }

  // Trial steps from unit coordinates `start` (whitened residuals `r`
  // there) in one batch: the frozen Jacobian's Gauss-Newton step, a
  // quarter and a sixteenth of it, inside the unit box. The best one if it
  // lowers the objective below r's; nothing otherwise. A refit from
  // `start` spends its few iterations halving a step that, for an effect
  // whose response saturates, overshoots by tens of times (its column is
  // a secant at the typical strength): on a closed form it stayed at the
  // neutral value where these steps find the effect (the seed diagnosis:
  // three contenders refitted from the null refit's end, ~4 batches of the
  // 12 tests each, all ending at the neutral value).
  struct Probed {
    bool lowered = false;
    std::map<std::string, double> start;  // its unit coordinates
    int evaluations = 0;
  };
  Probed Probe(const ParameterSpace& ms, const std::map<std::string, double>& start,
               const Eigen::VectorXd& r) {
    Probed out;
    const Eigen::MatrixXd J = WhitenedJacobian(ms);
    const Eigen::VectorXd step = J.completeOrthogonalDecomposition().solve(-r);
    const std::vector<double> x0 = UnitStart(ms, start);
    const auto names = ms.FreeNames();
    std::vector<ParameterSpace> pts;
    std::vector<std::vector<double>> xs;
    for (const double t : {1.0, 0.25, 0.0625}) {
      std::vector<double> x = x0;
      for (size_t j = 0; j < x.size(); ++j)
        x[j] = std::clamp(x0[j] + t * step[static_cast<Eigen::Index>(j)], 0.0, 1.0);
      ParameterSpace p = ms;
      p.SetFreeValues(p.FromUnit(x));
      pts.push_back(p);
      xs.push_back(std::move(x));
    }
    const auto ev = evaluator_.Evaluate(pts, o.packing_seeds);
    out.evaluations = static_cast<int>(pts.size());
    double best = r.squaredNorm();
    for (size_t i = 0; i < ev.size(); ++i) {
      if (!ev[i].ok) continue;
      const double obj = ev[i].r.cwiseProduct(located.noise.weight).squaredNorm();
      if (obj < best) {
        best = obj;
        out.lowered = true;
        out.start = start;
        for (size_t j = 0; j < names.size(); ++j) out.start[names[j]] = xs[i][j];
      }
    }
    return out;
  }

  // The current point's unit coordinates with `w`'s free parameters where
  // its refit ended: the start of a refit that goes on from there.
  std::map<std::string, double> EndOf(const Refitted& w) const {
    std::map<std::string, double> end = state.unit;
    const auto names = w.fit.FreeNames();
    for (size_t j = 0; j < names.size(); ++j) end[names[j]] = w.summary.best_unit[j];
    return end;
  }

  // The standard error of free parameter `name` at a polished refit, from
  // the refit's own Jacobian there (marginal over the other free
  // parameters, the noise realisations' variance), converted from the unit
  // coordinate to the parameter's unit. Along a valley the effect shares
  // with the free parameters the projection leaves little of its column and
  // the error is large, as it should be; the linearised one at the start
  // does not see a response that saturates (docs/studies/diagnosis_selftest.md,
  // "Session 16").
  double RefitStandardError(const Refitted& w, const std::string& name) const {
    const auto names = w.fit.FreeNames();
    const auto k =
        static_cast<Eigen::Index>(std::find(names.begin(), names.end(), name) - names.begin());
    if (k >= w.jacobian.cols()) throw std::logic_error("no free parameter " + name);
    const Eigen::VectorXd white = located.noise.white_kpa2.cwiseProduct(located.noise.weight)
                                      .cwiseProduct(located.noise.weight);
    const double se_unit =
        MarginalStandardError(w.jacobian, k, located.noise.WhitenedIndependent(), white);
    // d(value)/d(unit) at the point, by a central difference of the map.
    std::vector<double> lo = w.summary.best_unit, hi = lo;
    const double h = 1e-6;
    lo[k] -= h;
    hi[k] += h;
    const double dvdu = (w.fit.FromUnit(hi)[k] - w.fit.FromUnit(lo)[k]) / (2 * h);
    return se_unit * std::fabs(dvdu);
  }

  // The interval of effect parameter `name` of the refit `w` from its
  // profile (profile_interval.h): the model at profile_points more values
  // over the parameter's range, the others moved by the Gauss-Newton step
  // of the frozen Jacobian (one batch: the score along the profiled
  // direction is orthogonal to their errors), plus the refit itself and,
  // at the neutral value, the null refit (`null_r`, whitened; empty = run
  // that point too).
  //
  // `admissible_hi` is the parameter's own upper bound when the profile's
  // range stops short of it (an effect's model range is capped at typical /
  // free_step, ModelSpace): an interval open at the range's top is reported
  // up to it, since nothing the profile ran excludes the strengths above.
  //
  // `better`: set to the profile's run point inside the interval of the
  // lowest objective when that is lower than the refit's own (a refit
  // stopped short along a curved valley, which the profile's refits then
  // followed) or the refit's value is outside the interval, so that the
  // step's estimate is inside its interval.
  void Profile(const Refitted& w, const std::string& name, const Eigen::VectorXd& null_r,
               ModelStep* st, double admissible_hi = -HUGE_VAL, Refitted* better = nullptr) {
    st->interval.level = o.interval_level;
    if (o.profile_points == 0) {
      st->interval.method = "none: profile_points = 0";
      return;
    }
    const auto names = w.fit.FreeNames();
    const auto k =
        static_cast<Eigen::Index>(std::find(names.begin(), names.end(), name) - names.begin());
    const Eigen::MatrixXd J = WhitenedJacobian(w.fit);
    Eigen::MatrixXd others(J.rows(), J.cols() - 1);
    for (Eigen::Index j = 0, c = 0; j < J.cols(); ++j)
      if (j != k) others.col(c++) = J.col(j);
    // The others' response to a unit move of the parameter, to first order.
    const Eigen::VectorXd follow =
        others.cols() > 0
            ? Eigen::VectorXd(-others.completeOrthogonalDecomposition().solve(J.col(k)))
            : Eigen::VectorXd();
    const std::vector<double>& best = w.summary.best_unit;
    const Eigen::VectorXd& wt = located.noise.weight;
    auto value_at = [&](double u) {
      std::vector<double> x = best;
      x[k] = u;
      return w.fit.FromUnit(x)[k];
    };
    std::vector<ProfilePoint> points = {{value_at(best[k]), w.best.r.cwiseProduct(wt)}};
    std::vector<double> taken = {best[k]};  // unit coordinates of the points
    if (null_r.size() > 0) {
      // A refit that ended at (or next to) the neutral value shares its
      // profile point with the null refit: the lower of the two is the
      // profile there.
      if (std::fabs(best[k]) < 1e-3) {
        if (null_r.squaredNorm() < points.front().r.squaredNorm())
          points.front() = {value_at(0), null_r};
      } else {
        points.push_back({value_at(0), null_r});
        taken.push_back(0);
      }
    }
    int failed = 0;
    // Unit coordinates `x` with the profiled one at `g` and the others moved
    // by `step` (in their order), kept inside their unit range.
    auto moved = [&](const std::vector<double>& x, double g, const Eigen::VectorXd& step) {
      std::vector<double> out = x;
      out[k] = g;
      for (Eigen::Index j = 0, c = 0; j < static_cast<Eigen::Index>(x.size()); ++j)
        if (j != k) out[j] = std::clamp(x[j] + step[c++], 0.0, 1.0);
      return out;
    };
    // The unit coordinates of each run point, by its index in points (the
    // refit's and the null refit's are their own refits' optima).
    std::map<size_t, std::vector<double>> point_unit;
    std::map<size_t, Evaluated> point_eval;  // their runs' curves
    std::set<size_t> stuck;                  // a step of the others did not lower its objective
    std::set<size_t> refined;                // the others refitted there
    // The fraction by which a point's last batch lowered its objective: more
    // than kStillMoving, and its end is not settled.
    std::map<size_t, double> drop;
    constexpr double kStillMoving = 0.1;
    // Runs the points at unit coordinates `grid` (one batch), each twice:
    // the others moved with the parameter to first order, and held where
    // they start; the lower objective is the point. The first-order move
    // extrapolates the effect's column, a secant from the neutral value to
    // the typical strength: for a response that saturates (or has a
    // threshold) it overshoots (undershoots) by the ratio of that secant
    // to the local slope, and the others then misfit for their own sake (a
    // saturating platen friction past its rise: z 1.6 at 0.27, 6.4 at 0.4
    // where the response is flat; held, flat). Along a curved valley the
    // move is the better one. Skips a point within `near_unit` of one
    // already taken.
    auto run = [&](const std::vector<double>& grid, double near_unit) {
      std::vector<ParameterSpace> pts;
      std::vector<double> units;
      std::vector<std::vector<double>> xs;
      std::vector<size_t> first;  // per value, its first run in pts
      for (double g : grid) {
        bool near = false;
        for (double u : taken) near = near || std::fabs(g - u) < near_unit;
        if (near) continue;
        // From the refit, or from the refitted point nearest to g on the
        // refit's side of it (the ends' runs after the refits: along the
        // valley, not the refit's tangent).
        const std::vector<double>* from = &best;
        for (const size_t r : refined) {
          const std::vector<double>& xr = point_unit.at(r);
          if ((xr[k] - best[k]) * (g - xr[k]) > 0 &&
              std::fabs(g - xr[k]) < std::fabs(g - (*from)[k]))
            from = &xr;
        }
        first.push_back(pts.size());
        units.push_back(g);
        const Eigen::VectorXd step = follow * (g - (*from)[k]);
        std::vector<std::vector<double>> at = {moved(*from, g, step)};
        if (others.cols() > 0 && at[0] != moved(*from, g, 0 * step))
          at.push_back(moved(*from, g, 0 * step));
        for (auto& x : at) {
          ParameterSpace p = w.fit;
          p.SetFreeValues(p.FromUnit(x));
          pts.push_back(p);
          xs.push_back(std::move(x));
        }
        taken.push_back(g);
      }
      if (pts.empty()) return;
      Log("model: profile of " + name + " at " + std::to_string(units.size()) +
          " more strengths, the others moved and held (one batch of " + std::to_string(pts.size()) +
          ")");
      const auto ev = evaluator_.Evaluate(pts, o.packing_seeds);
      st->interval.evaluations += static_cast<int>(pts.size());
      first.push_back(pts.size());
      for (size_t v = 0; v < units.size(); ++v) {
        size_t pick = SIZE_MAX;
        for (size_t i = first[v]; i < first[v + 1]; ++i)
          if (ev[i].ok && (pick == SIZE_MAX || ev[i].r.cwiseProduct(wt).squaredNorm() <
                                                   ev[pick].r.cwiseProduct(wt).squaredNorm()))
            pick = i;
        if (pick == SIZE_MAX) {
          ++failed;
          continue;
        }
        point_unit[points.size()] = xs[pick];
        point_eval[points.size()] = ev[pick];
        points.push_back({value_at(units[v]), ev[pick].r.cwiseProduct(wt)});
      }
    };
    // The others refitted where the first-order move left them off their
    // best: at the excluded points next to the interval's ends, while their
    // residual has a component in the others' span beyond the refit's own
    // and the noise's (chi-square, 99%), damped Gauss-Newton steps of the
    // others on the frozen Jacobian (1, 1/2 and 1/4 of the step, and the
    // refitted neighbour's others moved on along the tangent, in one batch;
    // the best kept if it lowers the objective), profile_refits batches in
    // all. Far along
    // a valley the others' best values curve away from the refit's tangent:
    // judged with them there, a point is excluded for their misfit, not
    // its own (the user workflow's suction case: objective 1.6e4 at 80 kPa
    // on the tangent, 105 after three steps, the refit's 101).
    Eigen::CompleteOrthogonalDecomposition<Eigen::MatrixXd> others_ls;
    if (others.cols() > 0) others_ls.compute(others);  // none free: nothing to refit
    auto in_span = [&](const Eigen::VectorXd& r) {
      return others.cols() > 0 ? (others * others_ls.solve(r)).squaredNorm() : 0.0;
    };
    const double span_limit =
        in_span(w.best.r.cwiseProduct(wt)) +
        (others.cols() > 0 ? gsl_cdf_chisq_Pinv(0.99, static_cast<double>(others.cols())) : 0.0);
    // The run points just outside the accepted piece, below and above it
    // (they place its ends; a point beyond them matters only once they are
    // accepted), where the others are still off their best (SIZE_MAX: none).
    auto unsettled_ends = [&](const ProfileInterval& at) {
      // Between runs, its ends are the runs next to the estimate: those.
      const bool own_ends = at.ok && !at.between_runs;
      const double from = own_ends ? at.lo : at.estimate, to = own_ends ? at.hi : at.estimate;
      std::array<size_t, 2> end = {SIZE_MAX, SIZE_MAX};
      for (const auto& [idx, x0] : point_unit) {
        const double v = points[idx].value;
        if (v < from && (end[0] == SIZE_MAX || v > points[end[0]].value)) end[0] = idx;
        if (v > to && (end[1] == SIZE_MAX || v < points[end[1]].value)) end[1] = idx;
      }
      for (size_t& idx : end)
        if (idx != SIZE_MAX && (stuck.count(idx) || in_span(points[idx].r) <= span_limit))
          idx = SIZE_MAX;
      return end;
    };
    int batches_left = o.profile_refits;  // over the coarse profile and its ends
    auto refit_excluded = [&](const std::function<ProfileInterval()>& interval) {
      for (; batches_left > 0; --batches_left) {
        const ProfileInterval at = interval();
        std::vector<ParameterSpace> pts;
        std::vector<size_t> which;
        std::vector<std::vector<double>> xs;
        for (const size_t idx : unsettled_ends(at)) {
          if (idx == SIZE_MAX) continue;
          const std::vector<double>& x0 = point_unit.at(idx);
          auto add = [&](std::vector<double> x) {
            ParameterSpace p = w.fit;
            p.SetFreeValues(p.FromUnit(x));
            pts.push_back(p);
            which.push_back(idx);
            xs.push_back(std::move(x));
          };
          const Eigen::VectorXd d = others_ls.solve(-points[idx].r);
          for (double damp : {1.0, 0.5, 0.25}) add(moved(x0, x0[k], damp * d));
          // Along the valley: from the refitted point next to it on the
          // centre's side, the others moved on by the tangent from there.
          size_t nb = SIZE_MAX;
          const double v = points[idx].value;
          for (const size_t r : refined) {
            const double u = points[r].value;
            if ((u - at.estimate) * (v - u) > 0 &&
                (nb == SIZE_MAX || std::fabs(v - u) < std::fabs(v - points[nb].value)))
              nb = r;
          }
          if (nb != SIZE_MAX) {
            const std::vector<double>& xn = point_unit.at(nb);
            add(moved(xn, x0[k], follow * (x0[k] - xn[k])));
          }
        }
        if (pts.empty()) return;
        const std::set<size_t> asked(which.begin(), which.end());
        for (size_t idx : asked) drop[idx] = 0;  // this batch's, over its candidates
        Log("model: profile of " + name + ": the others refitted at " +
            std::to_string(asked.size()) + " excluded strengths (one batch)");
        const auto ev = evaluator_.Evaluate(pts, o.packing_seeds);
        st->interval.evaluations += static_cast<int>(pts.size());
        st->interval.refitted_points += static_cast<int>(asked.size());
        std::set<size_t> lowered;
        for (size_t i = 0; i < ev.size(); ++i) {
          if (!ev[i].ok) continue;
          const Eigen::VectorXd r = ev[i].r.cwiseProduct(wt);
          if (r.squaredNorm() >= points[which[i]].r.squaredNorm()) continue;
          const double before = points[which[i]].r.squaredNorm();
          points[which[i]].r = r;
          point_unit[which[i]] = xs[i];
          point_eval[which[i]] = ev[i];
          lowered.insert(which[i]);
          refined.insert(which[i]);
          drop[which[i]] = std::max(drop[which[i]], 1 - r.squaredNorm() / before);
        }
        for (size_t idx : which)
          if (!lowered.count(idx)) stuck.insert(idx);
      }
    };
    // A coarse profile over the whole range, then one run at each end the
    // coarse one interpolated, so that an end inside a wide gap of the grid
    // rests on a run near it.
    std::vector<double> grid;
    if (null_r.size() == 0) grid.push_back(0);
    for (int i = 1; i <= o.profile_points; ++i)
      grid.push_back(static_cast<double>(i) / o.profile_points);
    run(grid, 1e-3);
    ProfileIntervalOptions po;
    po.level = o.interval_level;
    ProfileInterval pi;
    const double v0 = value_at(0), v1 = value_at(1);
    auto unit_of = [&](double v) { return (v - v0) / (v1 - v0); };
    // Pass 0 runs at the interval's ends the coarse grid interpolated, so
    // that an end inside a wide gap rests on a run near it, and later
    // passes at an end still interpolated across a gap wider than a
    // quarter of the interval; every pass runs at the estimate while no run is near it (a quarter
    // of the interval's width): the score's zero between run points, where the step's estimate is
    // to be taken from a run (the seed diagnosis' suction: refit 10.2 kPa, interval 18.6-29.9 kPa,
    // no run inside). Between runs (z jumps past both thresholds across one gap), the gap's
    // quarters as well: the zero interpolated across a gap where z is far from linear (a saturating
    // response: -86 at 0, 6.3 from 0.24 on) moves by a few per cent a pass; the quarters shrink the
    // bracket four times a pass.
    constexpr int kPasses = 4;
    for (int pass = 0; pass < kPasses; ++pass) {
      if (points.size() < 3) {
        st->interval.method = "none: " + std::to_string(failed) + " of the profile's runs failed";
        return;
      }
      auto interval = [&] {
        return ProfileIntervalOf(points, others, located.noise.WhitenedIndependent(),
                                 located.noise.WhiteWhitened(), po);
      };
      refit_excluded(interval);
      pi = interval();
      if (pass == kPasses - 1 || !pi.ok) break;
      std::vector<double> more;
      // An end whose nearest excluded run is farther than a quarter of the
      // interval: interpolated across a wide gap.
      double below = HUGE_VAL, above = HUGE_VAL;
      for (const double v : pi.values) {
        if (v < pi.lo) below = std::min(below, pi.lo - v);
        if (v > pi.hi) above = std::min(above, v - pi.hi);
      }
      const double quarter = (pi.hi - pi.lo) / 4;
      if (!pi.lo_at_range_end && (pass == 0 || below > quarter)) more.push_back(unit_of(pi.lo));
      if (!pi.hi_at_range_end && (pass == 0 || above > quarter)) more.push_back(unit_of(pi.hi));
      double gap = HUGE_VAL;
      for (const double v : pi.values) gap = std::min(gap, std::fabs(v - pi.estimate));
      if (pi.between_runs || gap > quarter) more.push_back(unit_of(pi.estimate));
      if (pi.between_runs)
        for (const double f : {0.25, 0.5, 0.75})
          more.push_back(unit_of(pi.lo + f * (pi.hi - pi.lo)));
      // Near: a twentieth of the interval (a narrow one can be a few
      // thousandths of the range: an end 0.0017 from a run, interpolated
      // from a z of -86 beyond it, excluded the truth).
      const int before = st->interval.evaluations;
      run(more, std::min(1e-3, (unit_of(pi.hi) - unit_of(pi.lo)) / 20));
      if (st->interval.evaluations == before) break;
    }
    for (size_t i = 0; i < pi.values.size(); ++i)
      st->interval.profile.push_back({pi.values[i], pi.z[i]});
    if (better && pi.ok) {
      // Among the run points inside the interval (the objective alone
      // would not do: on the DEM it jumps between neighbouring runs by
      // more than the score's threshold, and its lowest point can lie
      // outside, the seed diagnosis' 40 kPa against 18.6-29.9): the one of
      // the lowest objective, if it is below the refit's, or in any case
      // when the refit's own value is outside the interval.
      // Only runs the score accepts (between runs, the interval's ends are
      // rejected ones).
      std::map<double, double> z_at;
      for (size_t i = 0; i < pi.values.size(); ++i) z_at[pi.values[i]] = pi.z[i];
      auto accepted = [&](double v) {
        const auto it = z_at.find(v);
        return v >= pi.lo && v <= pi.hi && it != z_at.end() && std::fabs(it->second) <= pi.critical;
      };
      const double own = value_at(best[k]);
      const bool own_inside = accepted(own);
      size_t best_idx = SIZE_MAX;
      double best_obj = own_inside ? w.summary.best_objective : HUGE_VAL;
      for (const auto& [idx, x] : point_unit) {
        const double v = points[idx].value;
        if (accepted(v) && points[idx].r.squaredNorm() < best_obj) {
          best_obj = points[idx].r.squaredNorm();
          best_idx = idx;
        }
      }
      if (best_idx != SIZE_MAX) {
        *better = w;
        better->summary.best_unit = point_unit.at(best_idx);
        better->summary.best_objective = best_obj;
        better->fit.SetFreeValues(better->fit.FromUnit(better->summary.best_unit));
        better->best = point_eval.at(best_idx);
        better->jacobian.resize(0, 0);  // the polish's, at the refit's point
      }
    }
    st->interval.settled_lo = pi.lo;
    st->interval.settled_hi = pi.hi;
    if (pi.ok && o.profile_refits > 0) {
      // An end whose outer neighbour the refits left still moving (its last
      // batch lowered its objective by more than kStillMoving) is not shown
      // to bound the effect: widened to the range's end (conservative).
      auto ends = unsettled_ends(pi);
      for (size_t& idx : ends)
        if (idx != SIZE_MAX && !(refined.count(idx) && drop[idx] > kStillMoving)) idx = SIZE_MAX;
      if (ends[0] != SIZE_MAX) {
        st->interval.unsettled_below = true;
        pi.lo = std::min(pi.lo, v0);
        pi.lo_at_range_end = true;
      }
      if (ends[1] != SIZE_MAX) {
        st->interval.unsettled_above = true;
        pi.hi = std::max(pi.hi, v1);
        pi.hi_at_range_end = true;
      }
    }
    st->interval.lo = pi.lo;
    st->interval.hi = pi.hi;
    st->interval.open_below = pi.ok && pi.lo_at_range_end;
    st->interval.open_above = pi.ok && pi.hi_at_range_end;
    st->interval.searched_hi = v1;
    st->interval.between_runs = pi.ok && pi.between_runs;
    if (st->interval.open_above && admissible_hi > v1) st->interval.hi = admissible_hi;
    if (pi.ok)
      st->interval.method = "profile";
    else if (pi.lo_at_range_end && pi.hi_at_range_end)
      st->interval.method = "not bounded: " + pi.message;
    else
      st->interval.method = "none: " + pi.message;
    Log("model: " + name + " " + G(o.interval_level * 100) + "% interval " + G(st->interval.lo) +
        " .. " + G(st->interval.hi) + " (" + st->interval.method +
        (failed ? ", " + std::to_string(failed) + " runs failed" : "") + ")");
  }

  // 3. Switch on the best significant candidate, refit, keep if BIC falls;
  // then the next. The comparison is against the same refit without the
  // candidate (the null refit), not against the starting point: on a chaotic
  // DEM objective any refit of the free parameters finds a luckier point, so
  // a BIC drop from the start alone credits the candidate with what the
  // refit of the others did (session 6: membrane_restraint "kept" at a
  // value whose radial stress is under 0.5 kPa).
  ModelResult Run(const std::vector<CandidateScore>& ranking_in) {
    ParameterSpace at = pr.space;
    Eigen::VectorXd r = located.base.r;
    std::vector<size_t> on;
    std::vector<CandidateScore> ranking = ranking_in;
    double bic = located.bic_before;
    ModelResult res;
    res.after = located.base.fits;
    res.bic_after = bic;
    res.params_after = pr.params;
    for (int step = 0; step < o.max_effects; ++step) {
      // The significant candidates refitted at this step, best-ranked first;
      // from a flagged calibrated point every admissible one up to
      // flagged_refit_candidates (the first step only: after it the point
      // is a refit's).
      const bool wide = flagged_ && step == 0 && o.flagged_refit_candidates > 0;
      const int cap =
          wide ? std::max(o.refit_candidates, o.flagged_refit_candidates) : o.refit_candidates;
      std::vector<const CandidateScore*> contenders;
      auto choose = [&] {
        contenders.clear();
        for (const auto& c : ranking)
          if (c.admissible && (c.p_value < o.alpha || wide) &&
              static_cast<int>(contenders.size()) < cap)
            contenders.push_back(&c);
      };
      choose();
      // Nothing significant where the start differs from the recordings by
      // more than the noise: the free parameters' linear span covers the
      // mismatch, so the null refit (below) says whether they remove it —
      // the calibration had not converged — before "nothing is missing".
      const bool located_any = std::any_of(located.windows.begin(), located.windows.end(),
                                           [](const LocatedWindow& w) { return w.exceeds; });
      if (contenders.empty() && !(step == 0 && located_any && o.null_refit)) break;
      std::vector<const EffectDefinition*> effects;
      for (size_t k : on) effects.push_back(pr.candidates[k]);
      const int k_null = static_cast<int>(pr.free.size() + on.size());
      // One null refit for all contenders: it does not depend on them.
      double bic_null = bic;
      ParameterSpace null_point;
      int null_evaluations = 0;
      std::vector<TestFit> fits_null;
      Eigen::VectorXd null_r;  // whitened, for the profile's neutral point
      double objective_null = 0;
      std::map<std::string, double> null_unit;  // where it ended; empty: not better
      Evaluated null_best;                      // its runs there
      // Its rounds stopped by null_refit_rounds while still lowering BIC:
      // a contender given a refit more (from the profile's point, below)
      // is compared against one more round of it, not against a refit cut
      // short.
      bool null_capped = false;
      Refitted null_fit;
      const ParameterSpace ns = ModelSpace(pr, at, effects, state.widened);
      auto take_null = [&] {
        bic_null = located.noise.Bic(null_fit.best.r, k_null);
        fits_null = null_fit.best.fits;
        null_r = null_fit.best.r.cwiseProduct(located.noise.weight);
        objective_null = null_fit.summary.best_objective;
        null_point = null_fit.fit;
        null_best = null_fit.best;
      };
      // One more refit from `start` (by default its own end); true if it
      // lowered BIC (and was taken).
      auto null_round = [&](const std::string& what, std::map<std::string, double> start) {
        Refitted again = Refit(ns, start.empty() ? EndOf(null_fit) : start);
        null_evaluations += again.summary.evaluations;
        const double bic_again = located.noise.Bic(again.best.r, k_null);
        Log("model: null refit " + what + ": BIC " + G(bic_null) + " -> " + G(bic_again));
        if (bic_again >= bic_null) return false;
        null_fit = std::move(again);
        take_null();
        return true;
      };
      if (o.null_refit) {
        Log("model: null refit of " + std::to_string(ns.FreeCount()) +
            " parameters, no further effect (Ceres)");
        null_fit = Refit(ns);
        null_evaluations = null_fit.summary.evaluations;
        take_null();
        // Further rounds from its own end while one still lowers BIC by
        // min_bic_drop (DiagnosisOptions::null_refit_rounds).
        double last = bic;
        int round = 2;
        for (; round <= o.null_refit_rounds && bic_null <= last - o.min_bic_drop; ++round) {
          last = bic_null;
          if (!null_round("round " + std::to_string(round), {})) break;
        }
        null_capped = round > o.null_refit_rounds && bic_null <= last - o.min_bic_drop;
        Log("model: null refit BIC " + G(bic) + " -> " + G(bic_null));
        if (bic_null < bic) null_unit = EndOf(null_fit);
        // Scored again where the free parameters alone ended: the score
        // test assumes the model without the candidate at its optimum, and
        // at an unconverged start a nonlinear response of the free
        // parameters reads as a candidate's. When nothing was significant
        // at the start, the contenders are refitted from there too.
        if (!null_unit.empty()) {
          const bool none_at_start = contenders.empty();
          ranking = ScoreCandidates(pr, located, fp, null_fit.best.r, on);
          choose();
          if (none_at_start) state.unit = null_unit;
          Log("model: " + std::to_string(contenders.size()) +
              " significant contender(s) at the null refit's end");
        }
      }
      // The calibrated point was short of its optimum: said, with the null
      // refit as the result, unless a candidate is kept below.
      const bool unconverged = step == 0 && o.null_refit && bic_null <= bic - o.min_bic_drop;
      auto note_unconverged = [&] {
        UnconvergedCalibration& u = res.unconverged;
        u.found = true;
        u.bic_before = bic;
        u.bic_after = bic_null;
        u.evaluations = null_evaluations;
        u.strongest.clear();
        u.strongest_p = 1;
        if (!ranking.empty()) {
          u.strongest = ranking.front().effect;
          u.strongest_p = ranking.front().p_value;
        }
        res.after = fits_null;
        res.bic_after = bic_null;
        ParameterSpace np = null_point;
        np.SetFree({});
        res.params_after = ParamsFromSpace(np);
        res.params_after.effects = EffectsFromSpace(np);
      };
      if (contenders.empty()) {
        if (unconverged) note_unconverged();
        break;
      }
      if (wide && contenders.size() > 1)
        Log("model: the calibrated point has parameters at a limit; refitting " +
            std::to_string(contenders.size()) + " admissible candidates, significant or not");
      // Each contender's refit; the step takes the one with the lowest BIC
      // (the score test is linear at the start, the refit is not: two
      // candidates with near-parallel fingerprints rank by luck of the
      // noise, their refits by what they explain).
      ModelStep st;
      Refitted with;
      std::map<std::string, double> with_widened;  // its ranges
      size_t ci = 0;
      std::vector<ModelStep::Alternative> tried;
      for (const CandidateScore* c : contenders) {
        const size_t cc = CandidateIndex(c->effect);
        std::vector<const EffectDefinition*> e = effects;
        e.push_back(pr.candidates[cc]);
        const ParameterSpace ms = ModelSpace(pr, at, e, state.widened);
        Log("model: " + c->effect + " switched on, refitting " + std::to_string(ms.FreeCount()) +
            " parameters (Ceres)");
        Refitted w = Refit(ms);
        // A refit with the contender contains the null refit (the contender
        // at its neutral value): ending above it means the start misled it
        // (a calibration short of its optimum, a response far from linear;
        // on the DEM user workflow BIC 58.5 against the null refit's 46.2).
        // Refitted again from the null refit's end, where it starts at the
        // null objective and can only go down; the better of the two. Not
        // the first choice: from there the free parameters may already
        // stand in for the contender (a concealed pore pressure refitted to
        // 3.9e6 Pa from it, 4.7e6 from the start; truth 6e6).
        if (!null_unit.empty() && w.summary.best_objective > objective_null) {
          Log("model: " + c->effect + " refit ended above the null refit (objective " +
              G(w.summary.best_objective) + " > " + G(objective_null) +
              "); probing from the null refit's end");
          const Probed pb = Probe(ms, null_unit, null_r);
          int both = w.summary.evaluations + pb.evaluations;
          if (pb.lowered) {
            Log("model: " + c->effect +
                ": a step from the null refit's end lowers the objective; "
                "refitting from there");
            Refitted again = Refit(ms, pb.start);
            both += again.summary.evaluations;
            if (again.summary.best_objective < w.summary.best_objective) w = std::move(again);
          } else {
            // Its best point is the null refit's with the contender at its
            // neutral value: the model without it, whose runs those are.
            Log("model: " + c->effect +
                ": no step from the null refit's end lowers the "
                "objective; it stays at its neutral value there");
            w.summary.best_unit = UnitStart(ms, null_unit);
            w.summary.best_objective = objective_null;
            w.summary.best_residuals.assign(null_r.data(), null_r.data() + null_r.size());
            w.summary.local_message =
                "the null refit's end (no step from it lowered the objective)";
            w.fit = ms;
            w.fit.SetFreeValues(w.fit.FromUnit(w.summary.best_unit));
            w.best = null_best;
            w.jacobian.resize(0, 0);
          }
          w.summary.evaluations = both;
        }
        const EffectParameter& q = pr.candidates[cc]->parameters.front();
        const std::string pname = "effect." + c->effect + "." + q.name;
        // A refit that ended at the top of the effect's range, below its
        // bound: the range is where the search stopped, not the data. It is
        // widened (4x, up to the bound) and refitted from the end, while
        // that lowers the objective and ends at the top again (the user
        // workflow's 300 kPa suction against a 200 kPa range).
        std::map<std::string, double> widened = state.widened;
        for (int times = 0; times < 3; ++times) {
          const CalibrationParameter* cp = w.fit.Find(pname);
          if (cp->upper >= q.upper || cp->value < cp->lower + 0.95 * (cp->upper - cp->lower)) break;
          const double top = std::min(q.upper, cp->lower + 4 * (cp->upper - cp->lower));
          std::map<std::string, double> wider = widened;
          wider[pname] = top;
          std::map<std::string, double> start = EndOf(w);
          start[pname] *= (cp->upper - cp->lower) / (top - cp->lower);
          Log("model: " + c->effect + " refit ended at its range's top " + G(cp->upper) + " " +
              q.unit + ": the range widened to " + G(top) + ", refitted from there");
          Refitted again = Refit(ModelSpace(pr, at, e, wider), start);
          const int both = w.summary.evaluations + again.summary.evaluations;
          if (!(again.summary.best_objective < w.summary.best_objective)) {
            w.summary.evaluations = both;
            break;
          }
          w = std::move(again);
          w.summary.evaluations = both;
          widened = std::move(wider);
        }
        const double value = w.fit.Find(pname)->value;
        const double bic_w = located.noise.Bic(w.best.r, k_null + 1);
        Log("model: " + c->effect + " refitted: " + q.name + " = " + G(value) + " " + q.unit +
            ", BIC " + G(bic_w));
        const bool own = w.jacobian.size() > 0;
        const double se =
            own ? RefitStandardError(w, "effect." + c->effect + "." + q.name) : c->estimate_se;
        const std::string se_method = own ? "refit Jacobian" : "linearised at the start";
        tried.push_back({c->effect, value, bic_w, w.summary.evaluations, se, se_method, w.fit});
        if (tried.size() == 1 || bic_w < st.bic_after) {
          st = ModelStep{};
          st.effect = c->effect;
          st.parameter = c->parameter;
          st.unit = c->unit;
          st.value = value;
          st.se = se;
          st.se_method = se_method;
          st.bic_after = bic_w;
          st.evaluations = w.summary.evaluations;
          st.optimizer_message = w.summary.local_message;
          st.fits = w.best.fits;
          ci = cc;
          with = std::move(w);
          with_widened = widened;
        }
      }
      st.bic_before = bic;
      st.bic_null = bic_null;
      st.null_evaluations = null_evaluations;
      st.fits_null = fits_null;
      st.point = with.fit;
      st.null_point = null_point;
      for (const auto& t : tried)
        if (t.effect != st.effect) st.alternatives.push_back(t);
      const ParameterSpace& fit = with.fit;
      const Evaluated& best_eval = with.best;
      const EffectParameter& q = pr.candidates[ci]->parameters.front();
      Refitted better;
      Profile(with, "effect." + st.effect + "." + q.name, null_r, &st, q.upper, &better);
      if (!better.summary.best_unit.empty() &&
          better.summary.best_objective > with.summary.best_objective) {
        // Taken for lying inside the interval, not for its objective: the
        // others there are the profile's first-order guess, so the point is
        // refitted from (a refit stopped short along a curved valley, z
        // -12.8 at it; the profile's run at the score's zero, BIC 32.3
        // against the refit's 21.1 and the null refit's 25.8).
        Log("model: " + st.effect +
            ": the refit's own value is outside its interval; refitted "
            "from the profile's point inside it");
        Refitted again = Refit(better.fit, EndOf(better));
        st.evaluations += again.summary.evaluations;
        Log("model: " + st.effect + " refitted from the profile's point: " + q.name + " = " +
            G(again.fit.Find("effect." + st.effect + "." + q.name)->value) + " " + q.unit +
            ", objective " + G(better.summary.best_objective) + " -> " +
            G(again.summary.best_objective));
        if (again.summary.best_objective < better.summary.best_objective) {
          better = std::move(again);
        }
      }
      if (!better.summary.best_unit.empty()) {
        // The profile found a point below the refit's: the step's estimate,
        // curves and BIC are that point's (its interval is centred there).
        const double before = st.value;
        with = std::move(better);
        st.value = with.fit.Find("effect." + st.effect + "." + q.name)->value;
        st.bic_after = located.noise.Bic(with.best.r, k_null + 1);
        st.fits = with.best.fits;
        st.point = with.fit;
        st.refit_by_profile = true;
        Log("model: the profile found a better point than the refit: " + q.name + " " + G(before) +
            " -> " + G(st.value) + " " + q.unit + ", BIC " + G(st.bic_after));
      }
      if (null_capped && st.bic_after <= std::min(st.bic_before, st.bic_null) - o.min_bic_drop) {
        // The contender had its refit, its probes and its profile; the
        // null refit was stopped by its rounds while still lowering BIC.
        // Before the contender is kept, the null refit is repeated from the
        // contender's end (the free parameters where it left them, the
        // contender off): the same head start, so what is credited to the
        // contender is not the others' extra iterations.
        Log("model: the null refit was cut short by its rounds: refitted from " + st.effect +
            "'s end before it is kept");
        std::map<std::string, double> from = EndOf(with);
        for (auto& [pname, u] : from)
          if (!ns.Find(pname)) u = 0;  // the contender at its neutral value
        null_round("from " + st.effect + "'s end", from);
        null_capped = false;
        st.bic_null = bic_null;
        st.fits_null = fits_null;
        st.null_point = null_point;
      }
      // Kept on positive evidence (Kass & Raftery: a BIC drop of 2 or more)
      // against both the start and the null refit, not on any drop: a refit
      // that only trades one test's misfit for another's moves BIC by a
      // fraction of a unit.
      const bool bic_keeps =
          st.bic_after <= std::min(st.bic_before, st.bic_null) - o.min_bic_drop &&
          st.value > q.neutral;
      // The curves must agree: BIC weighs window means by their noise and can
      // fall while the curves a user checks get worse. With q alone recorded
      // the q curves are the whole evidence and must not get worse on
      // average; with the volume change too, q may pay for a fit of the
      // volume change the effect was found in, so BIC (over both) decides
      // and the disagreement is said, not acted on.
      const bool q_only = pr.volumetric_tests.empty();
      const bool curves_keep = CurvesImprove(res.after, &st);
      const std::string curves = "mean RMSE / peak " + G(100 * st.mean_rmse_relative_before) +
                                 "% -> " + G(100 * st.mean_rmse_relative_after) + "%, worse on " +
                                 std::to_string(st.curves_worse) + " of " +
                                 std::to_string(st.fits.size()) + " curves";
      const bool absence_excluded = AbsenceExcluded(st.interval);
      st.kept = bic_keeps && absence_excluded && (curves_keep || !q_only);
      if (bic_keeps && !absence_excluded)
        st.disagreement = "BIC falls " + G(st.bic_before) + " -> " + G(st.bic_after) +
                          " (the same refit without it: " + G(st.bic_null) + "), but its " +
                          DescribeInterval(st) +
                          "; with the noise measured on so few packings the recordings do not "
                          "establish it; not kept";
      else if (bic_keeps && !curves_keep && !q_only)
        st.disagreement = "the q curves get worse with it (" + curves +
                          ") while BIC over q and the recorded volume change falls " +
                          G(st.bic_before) + " -> " + G(st.bic_after) +
                          ": kept for the volume change, which q alone does not show";
      else if (bic_keeps && !curves_keep)
        st.disagreement = "the window statistic and the curves disagree: BIC " + G(st.bic_before) +
                          " -> " + G(st.bic_after) + " asks for it, but " + curves +
                          ": BIC rewards the noise-weighted windows it improves, the curves "
                          "count every point alike; not kept";
      else if (st.kept && 2 * st.curves_worse > static_cast<int>(st.fits.size()))
        st.disagreement = "most curves get worse with it (" + curves +
                          "): the gain is concentrated on the others";
      Log("model: " + st.effect + " " + q.name + " = " + G(st.value) + " " + q.unit + ", BIC " +
          G(st.bic_before) + " (null refit " + G(st.bic_null) + ") -> " + G(st.bic_after) +
          (st.kept ? " (kept)" : " (not kept)") +
          (st.disagreement.empty() ? "" : "; " + st.disagreement));
      res.steps.push_back(st);
      if (!st.kept) {
        if (unconverged) note_unconverged();
        break;
      }
      const auto fit_names = fit.FreeNames();
      for (size_t j = 0; j < fit_names.size(); ++j)
        state.unit[fit_names[j]] = with.summary.best_unit[j];
      at = fit;
      at.SetFree({});
      state.widened = with_widened;
      r = best_eval.r;
      on.push_back(ci);
      bic = st.bic_after;
      res.after = st.fits;
      res.bic_after = bic;
      // With the model's effects and the kept ones, so that `--params
      // params_after.toml` reruns the refitted model as it is.
      res.params_after = ParamsFromSpace(at);
      res.params_after.effects = EffectsFromSpace(at);
      // The verdict in the order the effects were added (most significant
      // first), at the latest refit's values.
      res.verdict.clear();
      for (size_t k : on) {
        const EffectParameter& qk = pr.candidates[k]->parameters.front();
        res.verdict.push_back(
            {pr.candidates[k]->name,
             {{qk.name, at.Find("effect." + pr.candidates[k]->name + "." + qk.name)->value}}});
      }
      ranking = ScoreCandidates(pr, located, fp, r, on);
    }
    return res;
  }

  // The profile interval of `name` (a free parameter, or a parameter of an
  // effect on in --params) at the calibrated point, as a refitted effect's
  // (Profile): the calibrated point is the best point, the others follow
  // the profiled parameter to first order. An effect parameter's column is
  // one finite difference (free_step of its unit range, on the
  // fingerprints' seed), as the free parameters' are.
  ParameterInterval IntervalAt(const std::string& name) {
    ParameterSpace at = pr.space;
    std::vector<std::string> names = pr.free;
    const bool free = std::find(names.begin(), names.end(), name) != names.end();
    if (!free) names.push_back(name);
    at.SetFree(names);
    std::map<std::string, double> unit = pr.unit;
    {
      const CalibrationParameter* c = at.Find(name);
      ParameterSpace one = pr.space;
      one.SetFree({name});
      unit[name] = one.ToUnit({c->value})[0];
    }
    if (!free) {
      std::vector<double> u = UnitStart(at, unit);
      const double h = u.back() + o.free_step > 1.0 ? -o.free_step : o.free_step;
      u.back() += h;
      ParameterSpace p = at;
      p.SetFreeValues(p.FromUnit(u));
      const Evaluated e = evaluator_.Evaluate({p}, {o.noise_seeds.front()})[0];
      if (!e.ok)
        throw std::runtime_error("the finite difference of " + name +
                                 " for its interval failed: " + e.error);
      state.extra_column[name] = (e.r - located.fingerprint_base_r) / h;
    }
    Refitted w;
    w.fit = at;
    w.summary.best_unit = UnitStart(at, unit);
    w.best = located.base;
    ModelStep st;
    Log("interval: profile of " + name + " at the calibrated point");
    Profile(w, name, Eigen::VectorXd(), &st);
    ParameterInterval iv;
    iv.parameter = name;
    iv.unit = at.Find(name)->unit;
    iv.value = at.Find(name)->value;
    iv.interval = st.interval;
    iv.evaluations = st.interval.evaluations + (free ? 0 : 1);
    return iv;
  }

 private:
  void Log(const std::string& m) const {
    if (log_) log_(m);
  }
  bool flagged_;
  const DiagnosisProblem& pr;
  const LocateResult& located;
  const Fingerprints& fp;
  const DiagnosisOptions& o;
  ResidualEvaluator& evaluator_;
  const DiagnosisLog& log_;
  struct {
    std::map<std::string, double> unit;
    std::map<size_t, Eigen::VectorXd> refit_column;
    // Per unit coordinate (kPa), for a requested interval of a parameter of
    // an effect on in --params (IntervalAt).
    std::map<std::string, Eigen::VectorXd> extra_column;
    // Effect parameters whose range a kept refit widened (ModelSpace).
    std::map<std::string, double> widened;
  } state;
};

}  // namespace

bool AbsenceExcluded(const ProfiledInterval& v) {
  if (v.method.rfind("not bounded", 0) == 0) return false;
  return !(v.method == "profile" && v.open_below);
}

bool CurvesImprove(const std::vector<TestFit>& before, ModelStep* st) {
  if (before.size() != st->fits.size())
    throw std::logic_error("CurvesImprove: " + std::to_string(before.size()) + " tests before, " +
                           std::to_string(st->fits.size()) + " after");
  st->mean_rmse_relative_before = st->mean_rmse_relative_after = 0;
  st->curves_worse = 0;
  const double n = static_cast<double>(std::max<size_t>(before.size(), 1));
  for (size_t t = 0; t < before.size(); ++t) {
    st->mean_rmse_relative_before += before[t].rmse_relative / n;
    st->mean_rmse_relative_after += st->fits[t].rmse_relative / n;
    st->curves_worse += st->fits[t].rmse_relative > before[t].rmse_relative;
  }
  return st->mean_rmse_relative_after <= st->mean_rmse_relative_before;
}

ModelResult ModelMissing(const DiagnosisProblem& problem, const LocateResult& located,
                         const Fingerprints& fingerprints,
                         const std::vector<CandidateScore>& ranking, ResidualEvaluator& evaluator,
                         const DiagnosisLog& log, bool flagged) {
  ModelStepper m(problem, located, fingerprints, evaluator, log, flagged);
  return m.Run(ranking);
}

std::vector<ParameterInterval> IntervalsAt(const DiagnosisProblem& problem,
                                           const LocateResult& located,
                                           const Fingerprints& fingerprints,
                                           ResidualEvaluator& evaluator, const DiagnosisLog& log) {
  ModelStepper m(problem, located, fingerprints, evaluator, log, false);
  std::vector<ParameterInterval> out;
  for (const auto& name : problem.options.intervals) out.push_back(m.IntervalAt(name));
  return out;
}

}  // namespace demcal
