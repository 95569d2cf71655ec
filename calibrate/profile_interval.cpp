#include "profile_interval.h"

#include <fmt/format.h>
#include <gsl/gsl_cdf.h>

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "calibrate/omitted_effect_score.h"

namespace demcal {

bool ProfileIntervalOptions::IsValid(std::string* error) const {
  if (!(level > 0 && level < 1)) {
    if (error) *error = "the interval's level must be in (0, 1), e.g. 0.95";
    return false;
  }
  if (!(run_divergence >= 0)) {
    if (error) *error = "a run's divergence must be >= 0 (0: a smooth model)";
    return false;
  }
  return true;
}

ProfileInterval ProfileIntervalOf(std::vector<ProfilePoint> points, const Eigen::MatrixXd& others,
                                  const std::vector<Eigen::VectorXd>& noise,
                                  const Eigen::VectorXd& white_variance,
                                  const ProfileIntervalOptions& options) {
  std::string why;
  if (!options.IsValid(&why)) throw std::invalid_argument("ProfileIntervalOf: " + why);
  if (points.size() < 3)
    throw std::invalid_argument("ProfileIntervalOf: a profile needs three points or more, got " +
                                std::to_string(points.size()));
  std::sort(points.begin(), points.end(),
            [](const ProfilePoint& a, const ProfilePoint& b) { return a.value < b.value; });
  const Eigen::Index n = points.front().r.size();
  for (size_t j = 0; j < points.size(); ++j) {
    if (points[j].r.size() != n)
      throw std::invalid_argument("ProfileIntervalOf: the points' residuals differ in length");
    if (j > 0 && !(points[j].value > points[j - 1].value))
      throw std::invalid_argument("ProfileIntervalOf: two points at the same value");
  }
  if (others.cols() > 0 && others.rows() != n)
    throw std::invalid_argument("ProfileIntervalOf: the others' Jacobian has the wrong rows");
  if (noise.empty() && white_variance.size() == 0)
    throw std::invalid_argument("ProfileIntervalOf: no noise realisations or white part");

  ProfileInterval out;
  out.level = options.level;
  const double first = points.front().value, last = points.back().value;
  for (const auto& p : points) out.values.push_back(p.value);
  // The profile's centre: the point of the smallest objective. The
  // profiled response's direction at a point: the least-squares slope of
  // the residuals on the value over it and its neighbours on each side
  // (local: far from the centre the response may turn, e.g. where the
  // others' predicted values reach their bounds), the others' span removed,
  // unit length; empty where the others reproduce it.
  size_t centre = 0;
  for (size_t j = 1; j < points.size(); ++j)
    if (points[j].r.squaredNorm() < points[centre].r.squaredNorm()) centre = j;
  // The slope's window grows until the response across it is this many
  // times one run's divergence (ProfileIntervalOptions::run_divergence).
  constexpr double kSlopeOverDivergence = 3;
  auto direction = [&](size_t c) -> Eigen::VectorXd {
    size_t from = c == 0 ? 0 : c == points.size() - 1 ? c - 2 : c - 1;
    size_t to = std::min(from + 3, points.size());
    for (;;) {
      double mean_value = 0;
      Eigen::VectorXd mean_r = Eigen::VectorXd::Zero(n);
      for (size_t j = from; j < to; ++j) {
        mean_value += points[j].value / static_cast<double>(to - from);
        mean_r += points[j].r / static_cast<double>(to - from);
      }
      Eigen::VectorXd slope = Eigen::VectorXd::Zero(n);
      double sxx = 0;
      for (size_t j = from; j < to; ++j) {
        slope += (points[j].value - mean_value) * (points[j].r - mean_r);
        sxx += (points[j].value - mean_value) * (points[j].value - mean_value);
      }
      slope /= sxx;
      const Eigen::VectorXd a = ProjectOut(others, slope);
      const bool wider = from > 0 || to < points.size();
      if (wider && a.norm() * std::sqrt(sxx) < kSlopeOverDivergence * options.run_divergence) {
        // The nearer of the next points below and above joins.
        const double vc = points[c].value;
        if (to == points.size() ||
            (from > 0 && vc - points[from - 1].value <= points[to].value - vc))
          --from;
        else
          ++to;
        continue;
      }
      if (!(a.squaredNorm() > 1e-10 * slope.squaredNorm()) || !(a.squaredNorm() > 0)) return {};
      return a.normalized();
    }
  };
  const Eigen::VectorXd u = direction(centre);
  if (u.size() == 0) {
    out.lo = first;
    out.hi = last;
    out.lo_at_range_end = out.hi_at_range_end = true;
    out.estimate = points[points.size() / 2].value;
    out.regions = {{first, last}};
    out.message =
        "the other free parameters reproduce the profiled response: the recordings do not "
        "bound this parameter";
    return out;
  }
  const NoiseVarianceAlong v = VarianceAlong(u, noise, white_variance, "ProfileIntervalOf");
  out.score_sd = std::sqrt(std::max(v.total(), 1e-300));
  out.effective_dof = v.effective_dof;
  out.critical = gsl_cdf_tdist_Pinv(0.5 + options.level / 2, std::max(out.effective_dof, 1.0));
  for (const auto& p : points) out.z.push_back(u.dot(p.r) / out.score_sd);

  // The accepted set {|z| <= t} of the piecewise-linear z(value): its
  // piece around the centre, and the zero crossing in it nearest the centre
  // (another piece: below).
  const double t = out.critical;
  const size_t m = points.size();
  out.estimate = out.values[centre];
  auto cross = [&](size_t j, double level) {  // on segment j..j+1
    const double z0 = out.z[j], z1 = out.z[j + 1];
    return out.values[j] + (level - z0) / (z1 - z0) * (out.values[j + 1] - out.values[j]);
  };
  // The zero crossing nearest the centre on segments [from, to); true if any.
  auto nearest_zero = [&](size_t from, size_t to) {
    double nearest = HUGE_VAL;
    for (size_t j = from; j < to && j + 1 < m; ++j)
      if (out.z[j] * out.z[j + 1] < 0 && std::fabs(cross(j, 0.0) - out.values[centre]) < nearest) {
        nearest = std::fabs(cross(j, 0.0) - out.values[centre]);
        out.estimate = cross(j, 0.0);
      }
    return nearest < HUGE_VAL;
  };
  // On the segments next to the centre: a crossing farther away is where
  // the response turned. Unless the centre itself is rejected: then the
  // crossing nearest it on any segment. The objective's lowest point can
  // sit away from the score's zero when the others at the points between
  // were moved off their best (a curved valley: z -2.7 at the centre, -0.9
  // and 2.4 at the next two points); "no value is consistent" would reject
  // the truth.
  const bool next_to_centre =
      out.z[centre] != 0 && nearest_zero(centre == 0 ? 0 : centre - 1, centre + 1);
  if (!next_to_centre && std::fabs(out.z[centre]) > t) out.centre_rejected = nearest_zero(0, m);
  // Per segment the sub-interval where |z| <= t; merged where they touch;
  // the piece holding the estimate.
  std::vector<std::pair<double, double>> pieces;
  for (size_t j = 0; j + 1 < m; ++j) {
    const double z0 = out.z[j], z1 = out.z[j + 1], x0 = out.values[j], x1 = out.values[j + 1];
    double a = 0, b = 1;
    if (z1 == z0) {
      if (std::fabs(z0) > t) continue;
    } else {
      a = (-t - z0) / (z1 - z0);
      b = (t - z0) / (z1 - z0);
      if (a > b) std::swap(a, b);
      a = std::max(a, 0.0);
      b = std::min(b, 1.0);
      if (a > b) continue;
    }
    const double xa = x0 + a * (x1 - x0), xb = x0 + b * (x1 - x0);
    if (!pieces.empty() && pieces.back().second >= xa)
      pieces.back().second = std::max(pieces.back().second, xb);
    else
      pieces.emplace_back(xa, xb);
  }
  const std::pair<double, double>* piece = nullptr;
  for (const auto& q : pieces)
    if (q.first <= out.estimate && out.estimate <= q.second) piece = &q;
  if (!piece) {
    out.lo = out.hi = out.estimate;
    out.message = fmt::format(
        "no value from {:.4g} to {:.4g} is consistent with the recordings: the residual along "
        "the parameter's response is {:.3g} noise s.d. at the best point of the profile",
        first, last, std::fabs(out.z[centre]));
    return out;
  }
  out.lo = piece->first;
  out.hi = piece->second;
  out.regions = {*piece};
  // A piece with no run inside it rests on the interpolation alone (only
  // when the centre is rejected: otherwise the centre is in it). z need
  // not be linear across the gap (an effect with a threshold: z 2.3 at
  // 0.05, -23 at 0.4, its zero near 0.2): the piece is widened to the runs
  // around it, between which the zero certainly is.
  bool run_inside = false;
  for (size_t j = 0; j < m; ++j)
    run_inside = run_inside || (out.values[j] >= out.lo && out.values[j] <= out.hi);
  if (!run_inside) {
    // The piece is inside [first, last] and holds no run: runs on both sides.
    for (size_t j = 0; j < m; ++j)
      if (out.values[j] < piece->first) out.lo = out.values[j];
    for (size_t j = m; j-- > 0;)
      if (out.values[j] > piece->second) out.hi = out.values[j];
    out.between_runs = true;
  }
  double hull_lo = piece->first, hull_hi = piece->second;
  // Another piece counts when a run in it passes its own score test too
  // (the response's direction there): a second fit, not the centre's
  // direction crossing zero where the response has turned.
  auto fits_here = [&](size_t j) {
    const Eigen::VectorXd uj = direction(j);
    if (uj.size() == 0) return true;  // the others reproduce it there: not rejected
    const NoiseVarianceAlong vj = VarianceAlong(uj, noise, white_variance, "ProfileIntervalOf");
    const double tj = gsl_cdf_tdist_Pinv(0.5 + options.level / 2, std::max(vj.effective_dof, 1.0));
    return std::fabs(uj.dot(points[j].r)) <= tj * std::sqrt(std::max(vj.total(), 1e-300));
  };
  for (const auto& q : pieces) {
    if (&q == piece) continue;
    bool second_fit = false;
    for (size_t j = 0; j < m && !second_fit; ++j)
      second_fit = out.values[j] >= q.first && out.values[j] <= q.second && fits_here(j);
    if (!second_fit) continue;
    out.regions.push_back(q);
    hull_lo = std::min(hull_lo, q.first);
    hull_hi = std::max(hull_hi, q.second);
    out.lo = std::min(out.lo, q.first);
    out.hi = std::max(out.hi, q.second);
  }
  std::sort(out.regions.begin(), out.regions.end());
  out.lo_at_range_end = hull_lo == first;  // never so between runs
  out.hi_at_range_end = hull_hi == last;
  out.ok = true;
  return out;
}

}  // namespace demcal
