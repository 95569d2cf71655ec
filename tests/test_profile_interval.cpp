// The profile interval (calibrate/profile_interval.h) on analytic models
// with DEM-like noise: a packing's share that is a smooth random curve per
// test (correlated along the curve), the recordings' white scatter, and, for
// the chaotic case, a fresh divergence at every run. Two other free
// parameters (an offset and a slope per test) are refitted at each profile
// point. Checks that the 95% interval covers the truth about 95% of the
// time (an overconfident interval fails here), that it agrees with the
// objective's profile where the model is linear, that a response that
// saturates gives an interval open at the range's end (where a standard
// error at the start would be narrow), and its bad input.
#include <algorithm>
#include <catch2/catch.hpp>
#include <cmath>
#include <random>

#include "calibrate/omitted_effect_score.h"
#include "calibrate/profile_interval.h"

using namespace demcal;
using Catch::Matchers::Contains;

namespace {

constexpr int kTests = 3, kPoints = 20, kN = kTests * kPoints;

double X(int g) { return (g + 1.0) / kPoints; }

// The effect's response at strength theta (range [0, 1]); `tau` > 0 makes
// it saturate: tau (1 - exp(-theta / tau)) instead of theta; `turns` makes
// it rise and fall back, 20 theta (1 - theta), so that theta and 1 - theta
// give the same curves.
Eigen::VectorXd Response(double theta, double tau, bool turns = false) {
  Eigen::VectorXd v(kN);
  const double m = turns     ? 20 * theta * (1 - theta)
                   : tau > 0 ? tau * (1 - std::exp(-theta / tau))
                             : theta;
  for (int t = 0; t < kTests; ++t)
    for (int g = 0; g < kPoints; ++g)
      v[t * kPoints + g] = 60.0 * m * (1 + t) * X(g) * (1 - X(g)) * std::exp(-X(g));
  return v;
}

// The other free parameters: an offset and a slope per test, shared (two
// columns), which the effect's response is not in the span of.
Eigen::MatrixXd Others() {
  Eigen::MatrixXd J(kN, 2);
  for (int t = 0; t < kTests; ++t)
    for (int g = 0; g < kPoints; ++g) {
      J(t * kPoints + g, 0) = 1.0;
      J(t * kPoints + g, 1) = X(g);
    }
  return J;
}

// A packing's share (a + b x per test, a, b ~ N(0, sd)) plus white scatter.
Eigen::VectorXd Noise(std::mt19937_64& g, double packing_sd, double white_sd) {
  std::normal_distribution<double> n(0, 1);
  Eigen::VectorXd e(kN);
  for (int t = 0; t < kTests; ++t) {
    const double a = packing_sd * n(g), b = packing_sd * n(g);
    for (int k = 0; k < kPoints; ++k) e[t * kPoints + k] = a + b * X(k) + white_sd * n(g);
  }
  return e;
}

struct Case {
  double tau = 0;          // saturation (0: linear)
  bool turns = false;      // rises and falls back (Response)
  double chaos_sd = 0;     // a fresh packing-like divergence per run
  double refit_error = 0;  // error of the others' refit at each point
  int realisations = 4;    // noise reruns behind the variance
};

struct Recording {
  double truth;
  Eigen::VectorXd y;
};

// The residuals at theta with the others refitted by least squares (plus
// `refit_error` x N(0, 1) in each), model - recording, whitened (unit
// white sd).
Eigen::VectorXd Residual(const Case& c, const Recording& rec, double theta, std::mt19937_64& g) {
  const Eigen::MatrixXd J = Others();
  Eigen::VectorXd m = Response(theta, c.tau, c.turns);
  if (c.chaos_sd > 0) m += Noise(g, c.chaos_sd, 0);
  const Eigen::VectorXd d = m - rec.y;
  Eigen::VectorXd x = -J.colPivHouseholderQr().solve(d);
  std::normal_distribution<double> n(0, c.refit_error);
  if (c.refit_error > 0) x += Eigen::Vector2d(n(g), n(g));
  return d + J * x;
}

ProfileInterval Interval(const Case& c, const Recording& rec, std::mt19937_64& g,
                         const std::vector<double>& grid, double level = 0.95,
                         double run_divergence = 0) {
  std::vector<ProfilePoint> pts;
  for (double v : grid) pts.push_back({v, Residual(c, rec, v, g)});
  // The noise of the residual, measured as the diagnosis does: reruns on
  // other packings (their differences from the model, chaos included), and
  // the white part known.
  std::vector<Eigen::VectorXd> noise;
  for (int k = 0; k < c.realisations; ++k)
    noise.push_back(Noise(g, std::hypot(0.8, c.chaos_sd), 0));
  ProfileIntervalOptions o;
  o.level = level;
  o.run_divergence = run_divergence;
  return ProfileIntervalOf(pts, Others(), noise, Eigen::VectorXd::Ones(kN), o);
}

Recording Record(const Case& c, double truth, std::mt19937_64& g) {
  return {truth, Response(truth, c.tau, c.turns) + Noise(g, 0.8, 1.0)};
}

std::vector<double> Grid(int points) {
  std::vector<double> v;
  for (int i = 0; i < points; ++i) v.push_back(static_cast<double>(i) / (points - 1));
  return v;
}

double Coverage(const Case& c, double truth, int recordings, uint64_t seed) {
  std::mt19937_64 g(seed);
  int in = 0;
  for (int k = 0; k < recordings; ++k) {
    const Recording rec = Record(c, truth, g);
    const ProfileInterval p = Interval(c, rec, g, Grid(7));
    in += p.ok && p.lo <= truth && truth <= p.hi;
  }
  return static_cast<double>(in) / recordings;
}

}  // namespace

TEST_CASE("profile interval: 95% coverage on a linear model with correlated noise", "[profile]") {
  const double c = Coverage(Case{}, 0.35, 1000, 11);
  INFO("coverage " << c);
  CHECK(c >= 0.92);
  CHECK(c <= 0.985);  // not so wide that it says nothing
}

TEST_CASE("profile interval: in the linear case it is the objective's profile, exactly",
          "[profile]") {
  // The objective's rise along the profile, min ||r||^2 over the others at
  // each theta, is s(theta)^2: the interval {rise <= t^2 var(u'e)} on a
  // fine grid has the score interval's ends.
  std::mt19937_64 g(3);
  const Case c;
  const Recording rec = Record(c, 0.4, g);
  const ProfileInterval p = Interval(c, rec, g, Grid(5));
  REQUIRE(p.ok);
  double fmin = HUGE_VAL, lo = HUGE_VAL, hi = -HUGE_VAL;
  std::vector<double> f;
  const int fine = 20001;
  for (int i = 0; i < fine; ++i) {
    f.push_back(Residual(c, rec, static_cast<double>(i) / (fine - 1), g).squaredNorm());
    fmin = std::min(fmin, f.back());
  }
  for (int i = 0; i < fine; ++i)
    if (f[i] - fmin <= p.critical * p.critical * p.score_sd * p.score_sd) {
      lo = std::min(lo, static_cast<double>(i) / (fine - 1));
      hi = std::max(hi, static_cast<double>(i) / (fine - 1));
    }
  INFO("score [" << p.lo << ", " << p.hi << "], objective's profile [" << lo << ", " << hi << "]");
  CHECK(p.lo == Approx(lo).margin(1e-4));
  CHECK(p.hi == Approx(hi).margin(1e-4));
  // And its half-width is t x the marginal standard error of the linear
  // fit (calibrate/omitted_effect_score.h) for the same noise.
  std::mt19937_64 g2(4);
  std::vector<Eigen::VectorXd> noise;
  for (int k = 0; k < 4; ++k) noise.push_back(Noise(g2, 0.8, 0));
  std::vector<ProfilePoint> pts;
  for (double v : Grid(5)) pts.push_back({v, Residual(c, rec, v, g)});
  const Eigen::VectorXd white = Eigen::VectorXd::Ones(kN);
  const ProfileInterval q = ProfileIntervalOf(pts, Others(), noise, white);
  REQUIRE(q.ok);
  REQUIRE(!q.lo_at_range_end);
  REQUIRE(!q.hi_at_range_end);
  Eigen::MatrixXd J(kN, 3);
  J << Others(), Response(1.0, 0);
  CHECK((q.hi - q.lo) / 2 ==
        Approx(q.critical * MarginalStandardError(J, 2, noise, white)).epsilon(1e-9));
}

TEST_CASE("profile interval: coverage holds with chaos at every run and others refitted roughly",
          "[profile]") {
  Case c;
  c.chaos_sd = 0.4;     // half the packing noise, fresh at every point
  c.refit_error = 0.3;  // the others' predicted values off by 0.3 s.d.-units
  const double cov = Coverage(c, 0.35, 1000, 12);
  INFO("coverage " << cov);
  CHECK(cov >= 0.92);
}

TEST_CASE("profile interval: runs refined close together, with chaos, average the direction",
          "[profile]") {
  // A coarse grid of six and eight runs 0.02 apart around the truth (the
  // refinement's passes), a fresh divergence at every run as large as the
  // packing noise: the slope between runs 0.02 apart is mostly their
  // divergences, and the score along it zigzags; the window grown until
  // the response across it is three times a run's divergence, it is the
  // response's.
  Case c;
  c.chaos_sd = 0.8;
  std::vector<double> grid = Grid(6);
  for (int i = 0; i < 8; ++i) grid.push_back(0.27 + 0.02 * i);
  std::sort(grid.begin(), grid.end());
  // A run's divergence (a + b x per test, a, b ~ N(0, chaos_sd), white sd
  // 1): its expected norm.
  double mean_x2 = 0;
  for (int k = 0; k < kPoints; ++k) mean_x2 += X(k) * X(k) / kPoints;
  const double divergence = c.chaos_sd * std::sqrt(kN * (1 + mean_x2));
  const int n = 300;
  int in[2] = {0, 0}, whole[2] = {0, 0};
  double width[2] = {0, 0};
  for (int w = 0; w < 2; ++w) {
    std::mt19937_64 g(41);
    for (int k = 0; k < n; ++k) {
      const Recording rec = Record(c, 0.35, g);
      const ProfileInterval p = Interval(c, rec, g, grid, 0.95, w == 0 ? 0.0 : divergence);
      in[w] += p.ok && p.lo <= 0.35 && 0.35 <= p.hi;
      whole[w] += p.ok && p.lo_at_range_end && p.hi_at_range_end;
      width[w] += p.ok ? (p.hi - p.lo) / n : 1.0 / n;
    }
  }
  INFO("neighbours: covering " << in[0] << ", the whole range " << whole[0] << ", mean width "
                               << width[0] << "; window grown with the divergence: covering "
                               << in[1] << ", the whole range " << whole[1] << ", mean width "
                               << width[1]);
  CHECK(in[1] >= 0.92 * n);
  CHECK(whole[1] <= 0.05 * n);
  // The neighbours alone: every value accepted on a fifth of the draws or
  // more (measured 89 of 300), the intervals twice as wide.
  CHECK(whole[0] >= 0.2 * n);
  CHECK(width[1] < 0.7 * width[0]);
}

TEST_CASE("profile interval: a saturating response is open at the range's end, and covers",
          "[profile]") {
  // Response tau (1 - exp(-theta / tau)) with tau = 0.15: above ~0.45 the
  // curves hardly move, so a truth of 0.6 cannot be told from 1.0.
  Case c;
  c.tau = 0.15;
  std::mt19937_64 g(21);
  int open = 0, in = 0;
  const int n = 400;
  for (int k = 0; k < n; ++k) {
    const Recording rec = Record(c, 0.6, g);
    const ProfileInterval p = Interval(c, rec, g, Grid(7));
    open += p.ok && p.hi_at_range_end;
    in += p.ok && p.lo <= 0.6 && 0.6 <= p.hi;
  }
  INFO("open at the top " << open << " of " << n << ", covering " << in);
  CHECK(open >= 0.9 * n);
  CHECK(in >= 0.92 * n);
  // A truth on the rising part is bounded on both sides most of the time.
  Case lin = c;
  lin.tau = 0;
  std::mt19937_64 g3(22);
  int bounded = 0;
  for (int k = 0; k < 100; ++k) {
    const Recording rec = Record(lin, 0.3, g3);
    const ProfileInterval p = Interval(lin, rec, g3, Grid(7));
    bounded += p.ok && !p.hi_at_range_end && !p.lo_at_range_end;
  }
  CHECK(bounded >= 90);
}

TEST_CASE("profile interval: the piece around the best point, not where the response turns",
          "[profile]") {
  // s(theta) = -10, 0, 10 around the best point along e1; then the response
  // turns into e3 (a direction the noise does not explain) and the centre's
  // score crosses zero again far from it (z -0.5 at 0.75) with no fit there:
  // that run's own score test (the response's direction from its
  // neighbours) rejects it, so the interval is the piece around 0.25.
  const Eigen::Index n = 10;
  const Eigen::VectorXd e1 = Eigen::VectorXd::Unit(n, 0), e3 = Eigen::VectorXd::Unit(n, 2);
  const std::vector<Eigen::VectorXd> noise = {e1, -e1, e1, -e1};  // sd 1 along e1, 4 dof
  std::vector<ProfilePoint> pts;
  const double z[] = {-10, 0, 10, -0.5, 8}, turned[] = {0, 0, 0, 6, 12};
  for (int j = 0; j < 5; ++j) pts.push_back({0.25 * j, z[j] * e1 + turned[j] * e3});
  const ProfileInterval p = ProfileIntervalOf(pts, Eigen::MatrixXd(n, 0), noise, {});
  REQUIRE(p.ok);
  const double t = p.critical;
  CHECK(t == Approx(2.776).epsilon(1e-3));  // t_{0.975, 4}
  CHECK(p.estimate == Approx(0.25));
  CHECK(p.lo == Approx(0.25 - 0.25 * t / 10));
  CHECK(p.hi == Approx(0.25 + 0.25 * t / 10));
  CHECK(p.regions.size() == 1);
  CHECK(!p.lo_at_range_end);
  CHECK(!p.hi_at_range_end);
}

TEST_CASE("profile interval: a non-monotone profile's second fit is inside the interval",
          "[profile]") {
  // The same centre, but the far run fits in every direction (its residual
  // -0.5 s.d. along the response, nothing else): the recordings cannot
  // exclude it, so the interval is the hull of both pieces, the values
  // between them (rejected, z 10 at 0.5) inside it.
  const Eigen::Index n = 10;
  const Eigen::VectorXd e1 = Eigen::VectorXd::Unit(n, 0);
  const std::vector<Eigen::VectorXd> noise = {e1, -e1, e1, -e1};
  std::vector<ProfilePoint> pts;
  const double z[] = {-10, 0, 10, -0.5, 8};
  for (int j = 0; j < 5; ++j) pts.push_back({0.25 * j, z[j] * e1});
  const ProfileInterval p = ProfileIntervalOf(pts, Eigen::MatrixXd(n, 0), noise, {});
  REQUIRE(p.ok);
  const double t = p.critical;
  CHECK(p.estimate == Approx(0.25));  // the centre's zero, not the far one
  REQUIRE(p.regions.size() == 2);
  CHECK(p.regions[0].first == Approx(0.25 - 0.25 * t / 10));
  CHECK(p.regions[0].second == Approx(0.25 + 0.25 * t / 10));
  // z from 10 at 0.5 to -0.5 at 0.75 to 8 at 1.0: |z| <= t between the
  // crossings of +t on either side.
  CHECK(p.regions[1].first == Approx(0.5 + 0.25 * (10 - t) / 10.5));
  CHECK(p.regions[1].second == Approx(0.75 + 0.25 * (t + 0.5) / 8.5));
  CHECK(p.lo == Approx(p.regions[0].first));
  CHECK(p.hi == Approx(p.regions[1].second));
  CHECK(!p.hi_at_range_end);
  // Reaching the last run: open above.
  pts[4].r = 2 * e1;
  const ProfileInterval q = ProfileIntervalOf(pts, Eigen::MatrixXd(n, 0), noise, {});
  REQUIRE(q.ok);
  CHECK(q.regions.size() == 2);
  CHECK(q.hi == 1.0);
  CHECK(q.hi_at_range_end);
  CHECK(!q.lo_at_range_end);
}

TEST_CASE("profile interval: a response that turns back covers its twin too", "[profile]") {
  // 20 theta (1 - theta): the truth 0.3 and 0.7 give the same curves, so the
  // profile's best point falls near either, and the piece around it alone
  // would miss the truth whenever it falls near the twin. The hull of the
  // pieces that fit covers.
  Case c;
  c.turns = true;
  std::mt19937_64 g(31);
  const int n = 400;
  int in = 0, in_other_piece = 0, twin_too = 0;
  for (int k = 0; k < n; ++k) {
    const Recording rec = Record(c, 0.3, g);
    const ProfileInterval p = Interval(c, rec, g, Grid(11));
    if (!(p.ok && p.lo <= 0.3 && 0.3 <= p.hi)) continue;
    ++in;
    twin_too += p.lo <= 0.7 && 0.7 <= p.hi;
    bool in_estimates_piece = false;
    for (const auto& q : p.regions)
      in_estimates_piece = in_estimates_piece || (q.first <= p.estimate && p.estimate <= q.second &&
                                                  q.first <= 0.3 && 0.3 <= q.second);
    in_other_piece += !in_estimates_piece;
  }
  INFO("covering " << in << " of " << n << ", the truth only in another piece than the estimate's "
                   << in_other_piece << ", the twin inside too " << twin_too);
  CHECK(in >= 0.92 * n);
  // The centre's piece alone would have missed these (so this can fail).
  CHECK(in_other_piece >= 0.1 * n);
  CHECK(twin_too >= 0.8 * in);
}

TEST_CASE("profile interval: a rejected lowest point takes the score's zero nearest it",
          "[profile]") {
  // The others' misfit (e2, in their span) raises the objective away from
  // the first point, so it is the lowest, yet the score rejects it (z -3);
  // z crosses zero between the second and third points: the estimate is
  // there and the interval the piece around it, not "no value".
  const Eigen::Index n = 10;
  const Eigen::VectorXd e1 = Eigen::VectorXd::Unit(n, 0), e2 = Eigen::VectorXd::Unit(n, 1);
  const std::vector<Eigen::VectorXd> noise = {e1, -e1, e1, -e1};  // sd 1 along e1, 4 dof
  const double z[] = {-3, -1, 2, 5}, misfit[] = {0, 4, 4, 4};
  std::vector<ProfilePoint> pts;
  for (int j = 0; j < 4; ++j) pts.push_back({0.25 * j, z[j] * e1 + misfit[j] * e2});
  const ProfileInterval p = ProfileIntervalOf(pts, e2, noise, {});
  REQUIRE(p.ok);
  CHECK(p.centre_rejected);
  const double t = p.critical;
  CHECK(p.estimate == Approx(0.25 + 0.25 / 3));
  CHECK(p.lo == Approx(0.25 * (3 - t) / 2));
  CHECK(p.hi == Approx(0.5 + 0.25 * (t - 2) / 3));
  CHECK(!p.between_runs);  // the runs at 0.25 and 0.5 are inside it
  // Its lowest point accepted: the usual rule, not flagged.
  pts[0].r = -2 * e1;
  const ProfileInterval q = ProfileIntervalOf(pts, e2, noise, {});
  REQUIRE(q.ok);
  CHECK(!q.centre_rejected);
  // No run inside the piece (z -3, -2.9, 5, 8): between the runs at 0.25, 0.5.
  pts[0].r = -3 * e1;
  pts[1].r = -2.9 * e1 + 4 * e2;
  pts[2].r = 5 * e1 + 4 * e2;
  pts[3].r = 8 * e1 + 4 * e2;
  const ProfileInterval b = ProfileIntervalOf(pts, e2, noise, {});
  REQUIRE(b.ok);
  CHECK(b.between_runs);
  CHECK(b.estimate == Approx(0.25 + 0.25 * 2.9 / 7.9));
  CHECK(b.lo == 0.25);
  CHECK(b.hi == 0.5);
  CHECK(!b.lo_at_range_end);
  CHECK(!b.hi_at_range_end);
}

TEST_CASE("profile interval: a mismatch no value explains, and bad input", "[profile]") {
  std::mt19937_64 g(5);
  const Case c;
  // Recordings far outside what the effect can produce (the effect's whole
  // range is 0..1, the recording needs 6): no value is accepted.
  const Recording far = {6.0, Response(6.0, 0) + Noise(g, 0.8, 1.0)};
  const ProfileInterval p = Interval(c, far, g, Grid(5));
  CHECK(!p.ok);
  CHECK_THAT(p.message, Contains("no value from 0 to 1"));
  // Bad input.
  const Eigen::VectorXd r = Eigen::VectorXd::Zero(kN);
  const std::vector<Eigen::VectorXd> noise = {Eigen::VectorXd::Ones(kN)};
  CHECK_THROWS_WITH(ProfileIntervalOf({{0, r}, {1, r}}, Others(), noise, {}),
                    Contains("three points or more"));
  CHECK_THROWS_WITH(ProfileIntervalOf({{0, r}, {1, r}, {1, r}}, Others(), noise, {}),
                    Contains("same value"));
  CHECK_THROWS_WITH(
      ProfileIntervalOf({{0, r}, {0.5, Eigen::VectorXd::Zero(3)}, {1, r}}, Others(), noise, {}),
      Contains("differ in length"));
  CHECK_THROWS_WITH(ProfileIntervalOf({{0, r}, {0.5, r}, {1, r}}, Others(), {}, {}),
                    Contains("no noise"));
  ProfileIntervalOptions o;
  o.level = 1.2;
  CHECK_THROWS_WITH(ProfileIntervalOf({{0, r}, {0.5, r}, {1, r}}, Others(), noise, {}, o),
                    Contains("level must be in (0, 1)"));
  // A response the others reproduce: not bounded, said so.
  std::vector<ProfilePoint> flat;
  for (double v : {0.0, 0.5, 1.0}) flat.push_back({v, Others().col(0) * v});
  const ProfileInterval q = ProfileIntervalOf(flat, Others(), noise, {});
  CHECK(!q.ok);
  CHECK(q.lo_at_range_end);
  CHECK(q.hi_at_range_end);
  CHECK_THAT(q.message, Contains("reproduce"));
}
