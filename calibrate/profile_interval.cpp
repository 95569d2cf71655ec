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
  // The profiled response's direction: the least-squares slope of the
  // residuals on the value over every point (the chaos of single runs
  // averages out), the others' span removed.
  double mean_value = 0;
  Eigen::VectorXd mean_r = Eigen::VectorXd::Zero(n);
  for (const auto& p : points) {
    mean_value += p.value / points.size();
    mean_r += p.r / static_cast<double>(points.size());
  }
  Eigen::VectorXd slope = Eigen::VectorXd::Zero(n);
  double sxx = 0;
  for (const auto& p : points) {
    slope += (p.value - mean_value) * (p.r - mean_r);
    sxx += (p.value - mean_value) * (p.value - mean_value);
  }
  slope /= sxx;
  const Eigen::VectorXd a = ProjectOut(others, slope);
  if (!(a.squaredNorm() > 1e-10 * slope.squaredNorm()) || !(a.squaredNorm() > 0)) {
    out.lo = first;
    out.hi = last;
    out.lo_at_range_end = out.hi_at_range_end = true;
    out.estimate = points[points.size() / 2].value;
    out.message =
        "the other free parameters reproduce the profiled response: the recordings do not "
        "bound this parameter";
    return out;
  }
  const Eigen::VectorXd u = a.normalized();
  const NoiseVarianceAlong v = VarianceAlong(u, noise, white_variance, "ProfileIntervalOf");
  out.score_sd = std::sqrt(std::max(v.total(), 1e-300));
  out.effective_dof = v.effective_dof;
  out.critical = gsl_cdf_tdist_Pinv(0.5 + options.level / 2, std::max(out.effective_dof, 1.0));
  for (const auto& p : points) out.z.push_back(u.dot(p.r) / out.score_sd);

  // The accepted set {|z| <= t} of the piecewise-linear z(value); its hull.
  const double t = out.critical;
  double lo = HUGE_VAL, hi = -HUGE_VAL;
  auto take = [&](double x) {
    lo = std::min(lo, x);
    hi = std::max(hi, x);
  };
  for (size_t j = 0; j < points.size(); ++j)
    if (std::fabs(out.z[j]) <= t) take(out.values[j]);
  std::vector<double> crossings;
  for (size_t j = 0; j + 1 < points.size(); ++j) {
    const double x0 = out.values[j], x1 = out.values[j + 1], z0 = out.z[j], z1 = out.z[j + 1];
    for (double level : {-t, t, 0.0}) {
      if ((z0 - level) * (z1 - level) >= 0 || z0 == z1) continue;
      const double x = x0 + (level - z0) / (z1 - z0) * (x1 - x0);
      if (level == 0.0)
        crossings.push_back(x);
      else
        take(x);
    }
  }
  size_t best = 0;
  for (size_t j = 1; j < points.size(); ++j)
    if (std::fabs(out.z[j]) < std::fabs(out.z[best])) best = j;
  out.estimate = out.values[best];
  double nearest = HUGE_VAL;
  for (double x : crossings)
    if (std::fabs(x - out.values[best]) < nearest) {
      nearest = std::fabs(x - out.values[best]);
      out.estimate = x;
    }
  if (lo > hi) {
    out.lo = out.hi = out.estimate;
    out.message = fmt::format(
        "no value from {:.4g} to {:.4g} is consistent with the recordings: the residual along "
        "the parameter's response is at least {:.3g} noise s.d. everywhere",
        first, last, std::fabs(out.z[best]));
    return out;
  }
  out.ok = true;
  out.lo = lo;
  out.hi = hi;
  out.lo_at_range_end = std::fabs(out.z.front()) <= t;
  out.hi_at_range_end = std::fabs(out.z.back()) <= t;
  return out;
}

}  // namespace demcal
