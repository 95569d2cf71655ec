#include "calibrate/diagnosis/parameter_profile.h"

#include <fmt/format.h>
#include <gsl/gsl_cdf.h>

#include <algorithm>
#include <array>
#include <functional>
#include <map>
#include <set>

#include "calibrate/diagnosis/diagnosis_steps.h"
#include "calibrate/profile_interval.h"

namespace demcal {

namespace {

// One profile's runs and their state; Run() is the whole of it.
class Profiler {
 public:
  Profiler(const ProfileRequest& rq, const NoiseModel& noise, const DiagnosisOptions& o,
           ResidualEvaluator& evaluator, const DiagnosisLog& log)
      : rq_(rq), noise_(noise), o_(o), evaluator_(evaluator), log_(log), wt_(noise.weight) {
    const auto names = rq.fit.FreeNames();
    k_ = static_cast<Eigen::Index>(std::find(names.begin(), names.end(), rq.name) - names.begin());
    const Eigen::MatrixXd& J = rq.jacobian;
    others_.resize(J.rows(), J.cols() - 1);
    for (Eigen::Index j = 0, c = 0; j < J.cols(); ++j)
      if (j != k_) others_.col(c++) = J.col(j);
    // The others' response to a unit move of the parameter, to first order.
    if (others_.cols() > 0) {
      others_ls_.compute(others_);
      follow_ = -others_ls_.solve(J.col(k_));
    }
    v0_ = ValueAt(0);
    v1_ = ValueAt(1);
    batches_left_ = o.profile_refits;
  }

  ProfileResult Run() {
    ProfileResult out;
    out.interval.level = o_.interval_level;
    if (o_.profile_points == 0) {
      out.interval.method = "none: profile_points = 0";
      return out;
    }
    iv_ = &out.interval;
    StartPoints();
    // A coarse profile over the whole range.
    std::vector<double> grid;
    if (rq_.null_r.size() == 0) grid.push_back(0);
    for (int i = 1; i <= o_.profile_points; ++i)
      grid.push_back(static_cast<double>(i) / o_.profile_points);
    RunPoints(grid, 1e-3);
    ProfileInterval pi;
    if (!Refine(&pi)) return out;
    for (size_t i = 0; i < pi.values.size(); ++i) iv_->profile.push_back({pi.values[i], pi.z[i]});
    if (rq_.want_better && pi.ok) out.better = Better(pi);
    Finish(&pi);
    return out;
  }

 private:
  void Log(const std::string& m) const {
    if (log_) log_(m);
  }
  double ValueAt(double u) const {
    std::vector<double> x = rq_.best_unit;
    x[k_] = u;
    return rq_.fit.FromUnit(x)[k_];
  }
  double UnitOf(double v) const { return (v - v0_) / (v1_ - v0_); }
  ProfileInterval Interval() const {
    ProfileIntervalOptions po;
    po.level = o_.interval_level;
    // One run's divergence, whitened: the chaos probe measures two runs'
    // difference, sqrt(2) times one's.
    po.run_divergence = rq_.run_chaos_kpa / std::sqrt(2.0) * wt_.norm();
    return ProfileIntervalOf(points_, others_, noise_.WhitenedIndependent(), noise_.WhiteWhitened(),
                             po);
  }
  // Unit coordinates `x` with the profiled one at `g` and the others moved
  // by `step` (in their order), kept inside their unit range.
  std::vector<double> Moved(const std::vector<double>& x, double g,
                            const Eigen::VectorXd& step) const {
    std::vector<double> out = x;
    out[k_] = g;
    for (Eigen::Index j = 0, c = 0; j < static_cast<Eigen::Index>(x.size()); ++j)
      if (j != k_) out[j] = std::clamp(x[j] + step[c++], 0.0, 1.0);
    return out;
  }
  double InSpan(const Eigen::VectorXd& r) const {
    return others_.cols() > 0 ? (others_ * others_ls_.solve(r)).squaredNorm() : 0.0;
  }

  // The refit's end, and the null refit's at the neutral value.
  void StartPoints() {
    const std::vector<double>& best = rq_.best_unit;
    points_ = {{ValueAt(best[k_]), rq_.best.r.cwiseProduct(wt_)}};
    taken_ = {best[k_]};
    if (rq_.null_r.size() > 0) {
      // A refit that ended at (or next to) the neutral value shares its
      // profile point with the null refit: the lower of the two is the
      // profile there.
      if (std::fabs(best[k_]) < 1e-3) {
        if (rq_.null_r.squaredNorm() < points_.front().r.squaredNorm())
          points_.front() = {ValueAt(0), rq_.null_r};
      } else {
        points_.push_back({ValueAt(0), rq_.null_r});
        taken_.push_back(0);
      }
    }
    // The others refitted where the first-order move left them off their
    // best: while a point's residual has a component in the others' span
    // beyond the refit's own and the noise's (chi-square, 99%).
    span_limit_ =
        InSpan(rq_.best.r.cwiseProduct(wt_)) +
        (others_.cols() > 0 ? gsl_cdf_chisq_Pinv(0.99, static_cast<double>(others_.cols())) : 0.0);
  }

  // Runs the points at unit coordinates `grid` (one batch), each twice:
  // the others moved with the parameter to first order, and held where
  // they start; the lower objective is the point. The first-order move
  // extrapolates the effect's column, a secant from the neutral value to
  // the typical strength: for a response that saturates (or has a
  // threshold) it overshoots (undershoots) by the ratio of that secant to
  // the local slope, and the others then misfit for their own sake (a
  // saturating platen friction past its rise: z 1.6 at 0.27, 6.4 at 0.4
  // where the response is flat; held, flat). Along a curved valley the
  // move is the better one. Skips a point within `near_unit` of one
  // already taken.
  void RunPoints(const std::vector<double>& grid, double near_unit) {
    const std::vector<double>& best = rq_.best_unit;
    std::vector<ParameterSpace> pts;
    std::vector<double> units;
    std::vector<std::vector<double>> xs;
    std::vector<size_t> first;  // per value, its first run in pts
    for (double g : grid) {
      bool near = false;
      for (double u : taken_) near = near || std::fabs(g - u) < near_unit;
      if (near) continue;
      // From the refit, or from the refitted point nearest to g on the
      // refit's side of it (the ends' runs after the refits: along the
      // valley, not the refit's tangent).
      const std::vector<double>* from = &best;
      for (const size_t r : refined_) {
        const std::vector<double>& xr = point_unit_.at(r);
        if ((xr[k_] - best[k_]) * (g - xr[k_]) > 0 &&
            std::fabs(g - xr[k_]) < std::fabs(g - (*from)[k_]))
          from = &xr;
      }
      first.push_back(pts.size());
      units.push_back(g);
      const Eigen::VectorXd step = follow_ * (g - (*from)[k_]);
      std::vector<std::vector<double>> at = {Moved(*from, g, step)};
      if (others_.cols() > 0 && at[0] != Moved(*from, g, 0 * step))
        at.push_back(Moved(*from, g, 0 * step));
      for (auto& x : at) {
        ParameterSpace p = rq_.fit;
        p.SetFreeValues(p.FromUnit(x));
        pts.push_back(p);
        xs.push_back(std::move(x));
      }
      taken_.push_back(g);
    }
    if (pts.empty()) return;
    Log("model: profile of " + rq_.name + " at " + std::to_string(units.size()) +
        " more strengths, the others moved and held (one batch of " + std::to_string(pts.size()) +
        ")");
    const auto ev = evaluator_.Evaluate(pts, o_.packing_seeds);
    iv_->evaluations += static_cast<int>(pts.size());
    first.push_back(pts.size());
    for (size_t v = 0; v < units.size(); ++v) {
      size_t pick = SIZE_MAX;
      for (size_t i = first[v]; i < first[v + 1]; ++i)
        if (ev[i].ok && (pick == SIZE_MAX || ev[i].r.cwiseProduct(wt_).squaredNorm() <
                                                 ev[pick].r.cwiseProduct(wt_).squaredNorm()))
          pick = i;
      if (pick == SIZE_MAX) {
        ++failed_;
        continue;
      }
      point_unit_[points_.size()] = xs[pick];
      point_eval_[points_.size()] = ev[pick];
      points_.push_back({ValueAt(units[v]), ev[pick].r.cwiseProduct(wt_)});
    }
  }

  // The run points just outside the accepted piece, below and above it
  // (they place its ends; a point beyond them matters only once they are
  // accepted), where the others are still off their best (SIZE_MAX: none).
  std::array<size_t, 2> UnsettledEnds(const ProfileInterval& at) const {
    // Between runs, its ends are the runs next to the estimate: those.
    const bool own_ends = at.ok && !at.between_runs;
    const double from = own_ends ? at.lo : at.estimate, to = own_ends ? at.hi : at.estimate;
    std::array<size_t, 2> end = {SIZE_MAX, SIZE_MAX};
    for (const auto& [idx, x0] : point_unit_) {
      const double v = points_[idx].value;
      if (v < from && (end[0] == SIZE_MAX || v > points_[end[0]].value)) end[0] = idx;
      if (v > to && (end[1] == SIZE_MAX || v < points_[end[1]].value)) end[1] = idx;
    }
    for (size_t& idx : end)
      if (idx != SIZE_MAX && (stuck_.count(idx) || InSpan(points_[idx].r) <= span_limit_))
        idx = SIZE_MAX;
    return end;
  }

  // The run points between the interval's regions (a non-monotone
  // profile, profile_interval.h), rejected where the others are still off
  // their best: refitted too, since with the others there they may fit and
  // join the regions (the follow-up's suction: the truth 40 kPa at z 4.2
  // between 8.5-34.8 and 110-170 kPa, with the others moved to first order).
  std::vector<size_t> UnsettledBetween(const ProfileInterval& at) const {
    std::vector<size_t> out;
    if (!at.ok || at.regions.size() < 2) return out;
    for (const auto& [idx, x0] : point_unit_) {
      const double v = points_[idx].value;
      bool inside = false;
      for (const auto& q : at.regions) inside = inside || (v >= q.first && v <= q.second);
      if (v > at.lo && v < at.hi && !inside && !stuck_.count(idx) &&
          InSpan(points_[idx].r) > span_limit_)
        out.push_back(idx);
    }
    return out;
  }

  // The others refitted at the excluded points next to the interval's
  // ends and between its regions (UnsettledBetween): damped Gauss-Newton
  // steps of the others on the frozen Jacobian
  // (1, 1/2 and 1/4 of the step, and the refitted neighbour's others moved
  // on along the tangent, in one batch; the best kept if it lowers the
  // objective), profile_refits batches over the whole profile. Far along a
  // valley the others' best values curve away from the refit's tangent:
  // judged with them there, a point is excluded for their misfit, not its
  // own (the user workflow's suction case: objective 1.6e4 at 80 kPa on the
  // tangent, 105 after three steps, the refit's 101).
  void RefitExcluded() {
    for (; batches_left_ > 0; --batches_left_) {
      const ProfileInterval at = Interval();
      std::vector<ParameterSpace> pts;
      std::vector<size_t> which;
      std::vector<std::vector<double>> xs;
      std::vector<size_t> unsettled = UnsettledBetween(at);
      for (const size_t idx : UnsettledEnds(at))
        if (idx != SIZE_MAX) unsettled.push_back(idx);
      for (const size_t idx : unsettled) {
        const std::vector<double>& x0 = point_unit_.at(idx);
        auto add = [&](std::vector<double> x) {
          ParameterSpace p = rq_.fit;
          p.SetFreeValues(p.FromUnit(x));
          pts.push_back(p);
          which.push_back(idx);
          xs.push_back(std::move(x));
        };
        const Eigen::VectorXd d = others_ls_.solve(-points_[idx].r);
        for (double damp : {1.0, 0.5, 0.25}) add(Moved(x0, x0[k_], damp * d));
        // Along the valley: from the refitted point next to it on the
        // centre's side, the others moved on by the tangent from there.
        size_t nb = SIZE_MAX;
        const double v = points_[idx].value;
        for (const size_t r : refined_) {
          const double u = points_[r].value;
          if ((u - at.estimate) * (v - u) > 0 &&
              (nb == SIZE_MAX || std::fabs(v - u) < std::fabs(v - points_[nb].value)))
            nb = r;
        }
        if (nb != SIZE_MAX) {
          const std::vector<double>& xn = point_unit_.at(nb);
          add(Moved(xn, x0[k_], follow_ * (x0[k_] - xn[k_])));
        }
      }
      if (pts.empty()) return;
      const std::set<size_t> asked(which.begin(), which.end());
      for (size_t idx : asked) drop_[idx] = 0;  // this batch's, over its candidates
      Log("model: profile of " + rq_.name + ": the others refitted at " +
          std::to_string(asked.size()) + " excluded strengths (one batch)");
      const auto ev = evaluator_.Evaluate(pts, o_.packing_seeds);
      iv_->evaluations += static_cast<int>(pts.size());
      iv_->refitted_points += static_cast<int>(asked.size());
      std::set<size_t> lowered;
      for (size_t i = 0; i < ev.size(); ++i) {
        if (!ev[i].ok) continue;
        const Eigen::VectorXd r = ev[i].r.cwiseProduct(wt_);
        if (r.squaredNorm() >= points_[which[i]].r.squaredNorm()) continue;
        const double before = points_[which[i]].r.squaredNorm();
        points_[which[i]].r = r;
        point_unit_[which[i]] = xs[i];
        point_eval_[which[i]] = ev[i];
        lowered.insert(which[i]);
        refined_.insert(which[i]);
        drop_[which[i]] = std::max(drop_[which[i]], 1 - r.squaredNorm() / before);
      }
      for (size_t idx : which)
        if (!lowered.count(idx)) stuck_.insert(idx);
    }
  }

  // Up to kPasses: the refits at the ends, then more points. Pass 0 runs
  // at the interval's ends the coarse grid interpolated, so that an end
  // inside a wide gap rests on a run near it, and later passes at an end
  // still interpolated across a gap wider than a quarter of the interval;
  // every pass runs at the estimate while no run is near it (a quarter of
  // the interval's width): the score's zero between run points, where the
  // step's estimate is to be taken from a run (the seed diagnosis'
  // suction: refit 10.2 kPa, interval 18.6-29.9 kPa, no run inside).
  // Between runs (z jumps past both thresholds across one gap), the gap's
  // quarters as well: the zero interpolated across a gap where z is far
  // from linear (a saturating response: -86 at 0, 6.3 from 0.24 on) moves
  // by a few per cent a pass; the quarters shrink the bracket four times a
  // pass. False (the interval's method says why) when too few runs
  // succeeded.
  bool Refine(ProfileInterval* pi) {
    constexpr int kPasses = 4;
    for (int pass = 0; pass < kPasses; ++pass) {
      if (points_.size() < 3) {
        iv_->method = "none: " + std::to_string(failed_) + " of the profile's runs failed";
        return false;
      }
      RefitExcluded();
      *pi = Interval();
      if (pass == kPasses - 1 || !pi->ok) break;
      std::vector<double> more;
      // An end whose nearest excluded run is farther than a quarter of the
      // interval: interpolated across a wide gap.
      double below = HUGE_VAL, above = HUGE_VAL;
      for (const double v : pi->values) {
        if (v < pi->lo) below = std::min(below, pi->lo - v);
        if (v > pi->hi) above = std::min(above, v - pi->hi);
      }
      const double quarter = (pi->hi - pi->lo) / 4;
      if (!pi->lo_at_range_end && (pass == 0 || below > quarter)) more.push_back(UnitOf(pi->lo));
      if (!pi->hi_at_range_end && (pass == 0 || above > quarter)) more.push_back(UnitOf(pi->hi));
      double gap = HUGE_VAL;
      for (const double v : pi->values) gap = std::min(gap, std::fabs(v - pi->estimate));
      if (pi->between_runs || gap > quarter) more.push_back(UnitOf(pi->estimate));
      if (pi->between_runs)
        for (const double f : {0.25, 0.5, 0.75})
          more.push_back(UnitOf(pi->lo + f * (pi->hi - pi->lo)));
      // Near: a twentieth of the interval (a narrow one can be a few
      // thousandths of the range: an end 0.0017 from a run, interpolated
      // from a z of -86 beyond it, excluded the truth).
      const int before = iv_->evaluations;
      RunPoints(more, std::min(1e-3, (UnitOf(pi->hi) - UnitOf(pi->lo)) / 20));
      if (iv_->evaluations == before) break;
    }
    return true;
  }

  // Among the run points inside the interval (the objective alone would
  // not do: on the DEM it jumps between neighbouring runs by more than the
  // score's threshold, and its lowest point can lie outside, the seed
  // diagnosis' 40 kPa against 18.6-29.9): the one of the lowest objective,
  // if it is below the refit's, or in any case when the refit's own value
  // is outside the interval. Only runs the score accepts (between runs,
  // the interval's ends are rejected ones).
  std::optional<ProfileBetter> Better(const ProfileInterval& pi) const {
    std::map<double, double> z_at;
    for (size_t i = 0; i < pi.values.size(); ++i) z_at[pi.values[i]] = pi.z[i];
    auto accepted = [&](double v) {
      const auto it = z_at.find(v);
      return v >= pi.lo && v <= pi.hi && it != z_at.end() && std::fabs(it->second) <= pi.critical;
    };
    const bool own_inside = accepted(ValueAt(rq_.best_unit[k_]));
    size_t best_idx = SIZE_MAX;
    double best_obj = own_inside ? rq_.best_objective : HUGE_VAL;
    for (const auto& [idx, x] : point_unit_) {
      const double v = points_[idx].value;
      if (accepted(v) && points_[idx].r.squaredNorm() < best_obj) {
        best_obj = points_[idx].r.squaredNorm();
        best_idx = idx;
      }
    }
    if (best_idx == SIZE_MAX) return std::nullopt;
    return ProfileBetter{point_unit_.at(best_idx), best_obj, point_eval_.at(best_idx)};
  }

  // The interval's ends and words.
  void Finish(ProfileInterval* pi) {
    iv_->settled_lo = pi->lo;
    iv_->settled_hi = pi->hi;
    if (pi->ok && o_.profile_refits > 0) {
      // An end whose outer neighbour the refits left still moving (its last
      // batch lowered its objective by more than kStillMoving) is not shown
      // to bound the effect: widened to the range's end (conservative).
      constexpr double kStillMoving = 0.1;
      auto ends = UnsettledEnds(*pi);
      for (size_t& idx : ends) {
        const auto d = drop_.find(idx);
        if (idx != SIZE_MAX &&
            !(refined_.count(idx) && d != drop_.end() && d->second > kStillMoving))
          idx = SIZE_MAX;
      }
      if (ends[0] != SIZE_MAX) {
        iv_->unsettled_below = true;
        pi->lo = std::min(pi->lo, v0_);
        pi->lo_at_range_end = true;
      }
      if (ends[1] != SIZE_MAX) {
        iv_->unsettled_above = true;
        pi->hi = std::max(pi->hi, v1_);
        pi->hi_at_range_end = true;
      }
    }
    iv_->lo = pi->lo;
    iv_->hi = pi->hi;
    iv_->regions = pi->regions;
    iv_->open_below = pi->ok && pi->lo_at_range_end;
    iv_->open_above = pi->ok && pi->hi_at_range_end;
    iv_->searched_hi = v1_;
    iv_->between_runs = pi->ok && pi->between_runs;
    if (iv_->open_above && rq_.admissible_hi > v1_) iv_->hi = rq_.admissible_hi;
    if (pi->ok)
      iv_->method = "profile";
    else if (pi->lo_at_range_end && pi->hi_at_range_end)
      iv_->method = "not bounded: " + pi->message;
    else
      iv_->method = "none: " + pi->message;
    Log("model: " + rq_.name + " " + G(o_.interval_level * 100) + "% interval " + G(iv_->lo) +
        " .. " + G(iv_->hi) + " (" + iv_->method +
        (failed_ ? ", " + std::to_string(failed_) + " runs failed" : "") + ")");
  }

  const ProfileRequest& rq_;
  const NoiseModel& noise_;
  const DiagnosisOptions& o_;
  ResidualEvaluator& evaluator_;
  const DiagnosisLog& log_;
  const Eigen::VectorXd& wt_;  // the noise model's point weights
  ProfiledInterval* iv_ = nullptr;
  Eigen::Index k_ = 0;      // the profiled parameter's column
  Eigen::MatrixXd others_;  // the other free parameters' columns
  Eigen::CompleteOrthogonalDecomposition<Eigen::MatrixXd> others_ls_;
  Eigen::VectorXd follow_;  // their first-order move per unit of the parameter
  double v0_ = 0, v1_ = 0;  // the parameter's values at unit 0 and 1
  double span_limit_ = 0;
  std::vector<ProfilePoint> points_;
  std::vector<double> taken_;  // unit coordinates of the points
  int failed_ = 0;
  // The unit coordinates of each run point, by its index in points_ (the
  // refit's and the null refit's are their own refits' optima), and its
  // runs' curves.
  std::map<size_t, std::vector<double>> point_unit_;
  std::map<size_t, Evaluated> point_eval_;
  std::set<size_t> stuck_;    // a step of the others did not lower its objective
  std::set<size_t> refined_;  // the others refitted there
  // The fraction by which a point's last batch lowered its objective.
  std::map<size_t, double> drop_;
  int batches_left_ = 0;  // of profile_refits, over the coarse profile and its ends
};

}  // namespace

ProfileResult ProfileParameter(const ProfileRequest& request, const NoiseModel& noise,
                               const DiagnosisOptions& options, ResidualEvaluator& evaluator,
                               const DiagnosisLog& log) {
  Profiler p(request, noise, options, evaluator, log);
  return p.Run();
}

}  // namespace demcal
