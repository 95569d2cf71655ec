// The interval of one fitted parameter (a refitted effect's strength) from
// a profile: the model run at several values of it with the other free
// parameters refitted (or predicted by a Gauss-Newton step) at each, the
// interval being every value the recordings do not reject at the chosen
// level. No I/O, no runs: the points come from the caller.
//
// The test at each value theta is the score test of ScoreOmittedEffect
// inverted: with u the profiled response's direction at the profile's
// centre (its point of the smallest objective: the regression slope of the
// whitened residuals on theta over the centre and its neighbours, the
// others' Jacobian span removed, unit length), s(theta) = u'r(theta) is the
// part of the residual the parameter could still remove; at the best value
// it is zero, and under the noise it has variance var(u'e) (the
// realisations plus the white part, Welch-Satterthwaite degrees of freedom
// nu). theta is inside the interval when |s(theta)| <= t_{(1+level)/2, nu}
// sd(u'e); the interval is the piece of that set around the centre,
// extended to the hull of every other piece that holds a run passing its
// own score test too (u taken there, from its neighbours): far from the
// centre the response can turn and s cross zero again without a fit (then
// the run's own test rejects it), or the profile be non-monotone with a
// second fit (the follow-up's suction: z 0.55 at 24.7 kPa, 4.2 at the
// truth 40, 1.06 at 120, -1.40 at 160 kPa), which the recordings do not
// exclude, so neither does the interval.
//   - Why not the objective's rise: with correlated (packing) noise and a
//     chaotic model, ||r||^2 jumps between neighbouring runs by far more
//     than a chi^2_1 quantile; s(theta) sees only the part along u. In the
//     linear case the two agree exactly (the rise is s^2, the threshold
//     t^2 var(u'e)); tests/test_profile_interval.cpp shows both.
//   - Why the others need not be refitted exactly: u is orthogonal to the
//     others' Jacobian, so an error in their values changes s only to
//     second order.
//   - The centre rejected (|z| > t there: the others, moved along a
//     tangent, misfit away from it, so the objective's lowest run is not
//     the score's zero): the estimate is the zero crossing nearest it, and
//     a piece that holds no run is widened to the runs around it, since z
//     across a gap is interpolated (`centre_rejected`, `between_runs`).
//   - A response that saturates keeps |s| under the threshold up to the end
//     of the range: the interval is then open there (`hi_at_range_end`), as
//     the recordings cannot bound it, where a linearised standard error at
//     the start would report a narrow interval.
#pragma once
#include <Eigen/Dense>
#include <string>
#include <utility>
#include <vector>

namespace demcal {

struct ProfilePoint {
  double value = 0;   // the parameter, in its unit
  Eigen::VectorXd r;  // whitened residuals there, the others refitted
};

struct ProfileIntervalOptions {
  double level = 0.95;
  // The whitened norm of one run's own divergence from the smooth model
  // (a chaotic model's run-to-run scatter at a fixed packing; 0: a smooth
  // model). The response's direction at a point is the slope over it and
  // its neighbours; with runs close together on a chaotic model that slope
  // is mostly their divergences, and the score along it zigzags with the
  // runs (the follow-up's suction refined to 15 kPa apart: z -2.66, 1.97,
  // 2.74, -1.54 at 40, 60, 74, 80 kPa, every strength accepted). So the
  // slope's window grows, nearest points first, until the response across
  // it (|slope| sqrt(Sxx)) is kSlopeOverDivergence times this.
  double run_divergence = 0;
  bool IsValid(std::string* error) const;
};

struct ProfileInterval {
  bool ok = false;
  std::string message;  // why not ok, in a user's words
  double level = 0.95;
  // Where s(theta) crosses zero nearest the centre (the centre when it
  // does not cross), and the interval's ends.
  double estimate = 0, lo = 0, hi = 0;
  // The interval reaches the profile's lowest / highest value (the range's
  // ends when the points span it): it is open there.
  bool lo_at_range_end = false, hi_at_range_end = false;
  // The profile's point of the smallest objective is rejected: the estimate
  // is the score's zero nearest it, between run points (a run there shows
  // whether it fits).
  bool centre_rejected = false;
  // No run lies inside the piece where |z| <= t: lo and hi are the runs on
  // either side of it, since z between them is interpolated.
  bool between_runs = false;
  // The pieces the interval is the hull of, ascending (one: the centre's;
  // more: a non-monotone profile, the values between them rejected).
  std::vector<std::pair<double, double>> regions;
  double score_sd = 0, effective_dof = 0, critical = 0;  // sd(u'e), nu, t
  // Per point, ascending in value: s(theta) / sd(u'e).
  std::vector<double> values, z;
};

// Throws std::invalid_argument for fewer than three points, two at the same
// value, residuals of different lengths, no noise, or options not valid.
// `others`: the whitened Jacobian of the other free parameters (any column
// scale; may have zero columns).
ProfileInterval ProfileIntervalOf(std::vector<ProfilePoint> points, const Eigen::MatrixXd& others,
                                  const std::vector<Eigen::VectorXd>& noise,
                                  const Eigen::VectorXd& white_variance,
                                  const ProfileIntervalOptions& options = {});

}  // namespace demcal
