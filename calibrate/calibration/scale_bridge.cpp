#include "scale_bridge.h"

#include <gsl/gsl_cdf.h>

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace demcal {

namespace {

using Eigen::MatrixXd;
using Eigen::VectorXd;

VectorXd ToVector(const std::vector<double>& v) {
  return Eigen::Map<const VectorXd>(v.data(), static_cast<Eigen::Index>(v.size()));
}
std::vector<double> ToStd(const VectorXd& v) { return {v.data(), v.data() + v.size()}; }

MatrixXd ToMatrix(const std::vector<double>& j, size_t m, size_t n) {
  MatrixXd a(m, n);
  for (size_t i = 0; i < m; ++i)
    for (size_t k = 0; k < n; ++k) a(i, k) = j[i * n + k];
  return a;
}
std::vector<double> ToStd(const MatrixXd& a) {
  std::vector<double> j(static_cast<size_t>(a.size()));
  for (Eigen::Index i = 0; i < a.rows(); ++i)
    for (Eigen::Index k = 0; k < a.cols(); ++k) j[i * a.cols() + k] = a(i, k);
  return j;
}

double Squared(const std::vector<double>& r) {
  double s = 0;
  for (double v : r) s += v * v;
  return s;
}

// s.d. of F = |r|^2 under residual noise of covariance (1/2) d_t d_t^T per
// test t (d: the difference of two packings, so twice one packing's
// covariance): Var F = 4 r'Sr + 2 tr(S^2), tests independent.
double ObjectiveNoiseSd(const std::vector<double>& r, const std::vector<double>& d,
                        const std::vector<size_t>& blocks) {
  double var = 0;
  size_t o = 0;
  for (size_t b : blocks) {
    double rd = 0, dd = 0;
    for (size_t i = o; i < o + b; ++i) {
      rd += r[i] * d[i];
      dd += d[i] * d[i];
    }
    var += 2 * rd * rd + 0.5 * dd * dd;
    o += b;
  }
  return std::sqrt(var);
}

// The Levenberg-Marquardt step from u for the linear model r + J s, inside
// the box [0, 1] and the trust radius: the smallest damping whose step is
// within the radius, then coordinates that leave the box pinned to it and
// the rest solved again.
VectorXd TrustRegionStep(const VectorXd& u, const VectorXd& r, const MatrixXd& J, double radius) {
  const Eigen::Index n = u.size();
  std::vector<bool> pinned(n, false);
  VectorXd step = VectorXd::Zero(n);
  for (int pass = 0; pass <= n; ++pass) {
    std::vector<Eigen::Index> freeidx;
    for (Eigen::Index k = 0; k < n; ++k)
      if (!pinned[k]) freeidx.push_back(k);
    if (freeidx.empty()) break;
    const Eigen::Index nf = static_cast<Eigen::Index>(freeidx.size());
    MatrixXd Jf(J.rows(), nf);
    for (Eigen::Index k = 0; k < nf; ++k) Jf.col(k) = J.col(freeidx[k]);
    VectorXd rf = r;
    for (Eigen::Index k = 0; k < n; ++k)
      if (pinned[k]) rf += J.col(k) * step(k);
    const MatrixXd A = Jf.transpose() * Jf;
    const VectorXd g = Jf.transpose() * rf;
    VectorXd D = A.diagonal();
    const double dmax = std::max(D.maxCoeff(), 1e-300);
    for (Eigen::Index k = 0; k < nf; ++k) D(k) = std::max(D(k), 1e-9 * dmax);
    double budget = radius * radius;
    for (Eigen::Index k = 0; k < n; ++k)
      if (pinned[k]) budget -= step(k) * step(k);
    const double rad = std::sqrt(std::max(budget, 0.0));
    auto solve = [&](double lambda) {
      MatrixXd M = A;
      M.diagonal() += lambda * D;
      return VectorXd(M.ldlt().solve(-g));
    };
    // Damping relative to the diagonal; 1e-10 keeps a singular A solvable.
    double lo = 1e-10, hi = 1e10;
    VectorXd s = solve(lo);
    if (!(s.norm() <= rad) || !s.allFinite()) {
      for (int it = 0; it < 80; ++it) {
        const double mid = std::sqrt(lo * hi);
        const VectorXd t = solve(mid);
        if (t.allFinite() && t.norm() <= rad)
          hi = mid;
        else
          lo = mid;
      }
      s = solve(hi);
    }
    bool clipped = false;
    for (Eigen::Index k = 0; k < nf; ++k) {
      const Eigen::Index c = freeidx[k];
      const double x = u(c) + s(k);
      if (x < 0 || x > 1) {
        step(c) = std::clamp(x, 0.0, 1.0) - u(c);
        pinned[c] = true;
        clipped = true;
      } else {
        step(c) = s(k);
      }
    }
    if (!clipped) break;
  }
  return step;
}

// Seeds of other valleys: the cheap samples in order of their objective,
// each farther than `separation` from the start and from every seed taken.
std::vector<VectorXd> ValleySeeds(const std::vector<CheapSample>& samples, const VectorXd& start,
                                  double separation, int count) {
  std::vector<const CheapSample*> order;
  for (const CheapSample& c : samples) {
    if (c.unit.size() != static_cast<size_t>(start.size()))
      throw std::invalid_argument("scale bridge: a cheap sample has " +
                                  std::to_string(c.unit.size()) + " coordinates, not " +
                                  std::to_string(start.size()));
    if (std::isfinite(c.objective)) order.push_back(&c);
  }
  std::stable_sort(order.begin(), order.end(), [](const CheapSample* a, const CheapSample* b) {
    return a->objective < b->objective;
  });
  std::vector<VectorXd> seeds;
  for (const CheapSample* c : order) {
    if (static_cast<int>(seeds.size()) >= count) break;
    VectorXd x = ToVector(c->unit).cwiseMax(0.0).cwiseMin(1.0);
    bool far = (x - start).norm() > separation;
    for (const VectorXd& t : seeds) far = far && (x - t).norm() > separation;
    if (far) seeds.push_back(x);
  }
  return seeds;
}

std::vector<std::vector<double>> Residuals(const std::vector<PointEvaluation>& pe,
                                           const char* who) {
  std::vector<std::vector<double>> r;
  for (const auto& e : pe) {
    if (!e.ok)
      throw std::runtime_error(std::string("scale bridge: a ") + who + " run failed: " + e.error);
    r.push_back(e.residuals);
  }
  return r;
}

}  // namespace

bool ScaleBridgeOptions::IsValid(std::string* error) const {
  auto fail = [&](const std::string& m) {
    if (error) *error = m;
    return false;
  };
  if (max_target_evaluations < 2)
    return fail("bridge max_target_evaluations must be at least 2 (the start on two packings)");
  if (!(jacobian_step > 0 && jacobian_step <= 0.5))
    return fail("bridge jacobian_step must be in (0, 0.5] (unit coordinates)");
  if (!(initial_radius > 0) || !(min_radius > 0) || min_radius > initial_radius)
    return fail("bridge radii must be positive with min_radius <= initial_radius");
  if (!(progress_z >= 0)) return fail("bridge progress_z must be >= 0");
  if (probe_points < 0) return fail("bridge probe_points must be >= 0 (0: no valley probe)");
  if (valleys < 1) return fail("bridge valleys must be >= 1 (1: the start's valley alone)");
  if (!(valley_separation > 0))
    return fail("bridge valley_separation must be > 0 (unit coordinates)");
  if (valley_descent_steps < 0) return fail("bridge valley_descent_steps must be >= 0");
  if (!(interval_level > 0 && interval_level < 1))
    return fail("bridge interval_level must be in (0, 1)");
  if (!(undetermined_fraction > 0 && undetermined_fraction <= 1))
    return fail("bridge undetermined_fraction must be in (0, 1]");
  return true;
}

std::vector<BridgeParameterInterval> BridgeIntervals(const std::vector<double>& unit,
                                                     const std::vector<double>& jacobian,
                                                     const std::vector<double>& residuals,
                                                     const std::vector<double>& difference,
                                                     const std::vector<size_t>& blocks,
                                                     const ScaleBridgeOptions& options,
                                                     double* misfit_inflation) {
  const size_t n = unit.size(), m = residuals.size();
  const MatrixXd J = ToMatrix(jacobian, m, n);
  MatrixXd A = J.transpose() * J;
  // A ridge of 1e-9 of the mean diagonal: a direction the recordings do not
  // see gets a huge, finite variance (reported as not determined).
  const double ridge = 1e-9 * std::max(A.trace() / std::max<size_t>(n, 1), 1e-300);
  A.diagonal().array() += ridge;
  const MatrixXd G = A.ldlt().solve(J.transpose());  // n x m
  // The classical variance under independent point noise of the replicate's
  // size, s^2 [(J'J)^-1]_ii, as a floor: the sandwich alone gives a
  // parameter the residuals do not respond to (a zero column) a zero
  // variance, the classical one the ridge's huge one (not determined).
  const MatrixXd Ainv = A.ldlt().solve(MatrixXd::Identity(n, n));
  const double point_var = m > 0 ? Squared(difference) / static_cast<double>(m) : 0;
  // The Gauss-Newton step still left from `unit`: the bridge stops at an
  // evaluated point, not at the linear model's optimum, so the interval
  // carries the distance to it.
  const VectorXd left = -G * ToVector(residuals);
  // A model right up to the noise leaves |r|^2 ~ sum |d_t|^2 (the model's
  // and the recording's packing noise); above that the misfit is evidence
  // of more scatter than the replicate shows (Birge ratio).
  const double expected = Squared(difference);
  const double inflation = expected > 0 ? std::max(1.0, Squared(residuals) / expected) : 1.0;
  if (misfit_inflation) *misfit_inflation = inflation;
  std::vector<BridgeParameterInterval> out(n);
  for (size_t i = 0; i < n; ++i) {
    // The variance: the sum over tests of the squared projection of each
    // test's noise sample (unbiased whatever the correlation along a
    // curve). Its degrees of freedom (Satterthwaite) from the tests'
    // expected shares, |G_t|^2 |d_t|^2 / b_t (a test's noise taken as
    // equal on its points): the squared projections themselves are single
    // chi-square(1) draws and would put the degrees of freedom near 1.
    double var = 0, w = 0, w2 = 0;
    size_t o = 0;
    for (size_t b : blocks) {
      double a = 0, g2 = 0, d2 = 0;
      for (size_t k = o; k < o + b; ++k) {
        a += G(i, k) * difference[k];
        g2 += G(i, k) * G(i, k);
        d2 += difference[k] * difference[k];
      }
      var += a * a;
      const double e = g2 * d2 / std::max<size_t>(b, 1);
      w += e;
      w2 += e * e;
      o += b;
    }
    BridgeParameterInterval& iv = out[i];
    iv.unit = unit[i];
    iv.dof = w2 > 0 ? w * w / w2 : 1.0;
    var = std::max(var, point_var * Ainv(i, i));
    iv.se_unit = std::sqrt(var * inflation);
    const double q = gsl_cdf_tdist_Pinv(0.5 + 0.5 * options.interval_level, std::max(iv.dof, 1.0));
    const double half = q * iv.se_unit + std::fabs(left(i));
    iv.low_unit = std::clamp(unit[i] - half, 0.0, 1.0);
    iv.high_unit = std::clamp(unit[i] + half, 0.0, 1.0);
    iv.determined = (iv.high_unit - iv.low_unit) <= options.undetermined_fraction;
  }
  return out;
}

ScaleBridgeSummary BridgeScales(const ScaleBridgeProblem& p, const ScaleBridgeOptions& o,
                                const BridgeProgress& progress) {
  std::string err;
  if (!o.IsValid(&err)) throw std::invalid_argument(err);
  if (!p.cheap || !p.target) throw std::invalid_argument("scale bridge: a model is missing");
  if (!(p.noise_scale > 0)) throw std::invalid_argument("scale bridge: noise_scale must be > 0");
  const size_t n = p.start_unit.size();
  ScaleBridgeSummary s;
  auto note = [&](BridgeIteration it) {
    s.iterations.push_back(it);
    if (progress) progress(it);
  };
  size_t total = 0;
  for (size_t b : p.blocks) total += b;
  size_t m = 0;  // residuals per point, set by the first cheap batch
  auto cheap_batch = [&](const std::vector<std::vector<double>>& pts) {
    s.cheap_evaluations += static_cast<int>(pts.size());
    auto r = Residuals(p.cheap(pts), "cheap-scale");
    if (m == 0 && !r.empty()) {
      m = r[0].size();
      if (total != m)
        throw std::invalid_argument("scale bridge: the test blocks cover " + std::to_string(total) +
                                    " residuals of " + std::to_string(m));
    }
    for (const auto& v : r)
      if (v.size() != m)
        throw std::runtime_error("scale bridge: the cheap runs disagree in residual count");
    return r;
  };
  // The cheap model's Jacobian at u: central differences (one-sided at a
  // bound), u itself first, one batch.
  auto jacobian_points = [&](const VectorXd& u, std::vector<std::vector<double>>* pts) {
    pts->push_back(ToStd(u));
    for (size_t k = 0; k < n; ++k) {
      std::vector<double> a = ToStd(u), b = ToStd(u);
      a[k] = std::min(1.0, a[k] + o.jacobian_step);
      b[k] = std::max(0.0, b[k] - o.jacobian_step);
      pts->push_back(a);
      pts->push_back(b);
    }
  };
  auto cheap_jacobian = [&](const VectorXd& u) {
    std::vector<std::vector<double>> pts;
    jacobian_points(u, &pts);
    return std::make_pair(cheap_batch(pts), pts);
  };
  auto jacobian_of = [&](const std::vector<std::vector<double>>& r,
                         const std::vector<std::vector<double>>& pts, size_t o0) {
    MatrixXd J(m, n);
    for (size_t k = 0; k < n; ++k) {
      const double h = pts[o0 + 2 * k][k] - pts[o0 + 1 + 2 * k][k];
      if (h <= 0) throw std::runtime_error("scale bridge: a zero-width parameter range");
      for (size_t i = 0; i < m; ++i) J(i, k) = (r[o0 + 2 * k][i] - r[o0 + 1 + 2 * k][i]) / h;
    }
    ++s.jacobians;
    return J;
  };

  // 1. The cheap Jacobian at the start, with the start.
  MatrixXd J;
  {
    const auto [r, pts] = cheap_jacobian(ToVector(p.start_unit));
    J = jacobian_of(r, pts, 1);
    s.cheap_start_residuals = r[0];
    s.cheap_objective_start = Squared(r[0]);
  }

  // 2. The start at the target scale on the calibration's packing and on
  //    the replicate (the noise sample).
  const auto start = Residuals(p.target({{p.start_unit, 0}, {p.start_unit, 1}}), "target-scale");
  s.target_evaluations = 2;
  if (start[0].size() != m || start[1].size() != m)
    throw std::runtime_error("scale bridge: the target scale returned another residual count");
  s.noise_difference.resize(m);
  for (size_t i = 0; i < m; ++i) s.noise_difference[i] = start[1][i] - start[0][i];
  const double noise_norm = std::sqrt(Squared(s.noise_difference));
  const double scale2 = p.noise_scale * p.noise_scale;
  s.noise_objective = scale2 * Squared(s.noise_difference);
  s.start_residuals = start[0];
  s.objective_start = Squared(start[0]);
  VectorXd u = ToVector(p.start_unit), r = ToVector(start[0]);
  double f = s.objective_start;
  double radius = o.initial_radius;
  note({1, p.start_unit, f, f, radius, true, false, "start"});
  note({2, p.start_unit, Squared(start[1]), f, radius, false, false, "replicate packing"});
  auto sd_diff_at = [&](const VectorXd& res) {
    return std::sqrt(2.0) * ObjectiveNoiseSd(ToStd(res), s.noise_difference, p.blocks);
  };

  // The columns that move the residuals by less than the noise over half
  // the range: parameters the bridge cannot see where it stands (a
  // plateau: bonds too strong to break).
  auto flat_columns = [&](const MatrixXd& Jm) {
    std::vector<size_t> flat;
    for (size_t k = 0; k < n; ++k)
      if (0.5 * Jm.col(static_cast<Eigen::Index>(k)).norm() < noise_norm) flat.push_back(k);
    return flat;
  };
  bool fresh = true;                // J is the cheap model's at u (no Broyden update since)
  bool target_secant_here = false;  // a target step's Broyden update is in J
  VectorXd rc_u = ToVector(s.cheap_start_residuals);  // cheap residuals where J was made
  auto refresh = [&]() {
    const auto [rj, pj] = cheap_jacobian(u);
    J = jacobian_of(rj, pj, 1);
    rc_u = ToVector(rj[0]);
    fresh = true;
    target_secant_here = false;
  };

  // Valleys the bridge knows but does not stand in (a cheap valley, or one
  // it left): their state, to go on from or to report.
  struct Valley {
    VectorXd u, r, rc;  // point, target and cheap residuals there
    MatrixXd J;
    double f = 0, radius = 0;
    bool fresh = false;
    int id = -1;                 // the cheap valley it came from (-1: the start's)
    bool done = false;           // the bridge converged there: an alternative only
    bool target_secant = false;  // J carries a target step's Broyden update
    // What the linear model promises: the objective its next trust-region
    // step reaches (the bridge's own prediction), and where.
    double promise = 0;
    VectorXd bottom;
  };
  std::vector<Valley> pending;
  int valley_id = -1;  // where the bridge stands
  bool converged_here = false;
  auto promise_of = [&](Valley* v) {
    const VectorXd st = TrustRegionStep(v->u, v->r, v->J, v->radius);
    const double pr = (v->r + v->J * st).squaredNorm();
    v->promise = std::min(v->f, pr);
    v->bottom = pr < v->f ? VectorXd(v->u + st) : v->u;
  };
  auto here = [&]() {
    Valley v{u, r, rc_u, J, f, radius, fresh, valley_id, converged_here, target_secant_here, f, u};
    promise_of(&v);
    return v;
  };
  auto go_to = [&](const Valley& v) {
    u = v.u;
    r = v.r;
    rc_u = v.rc;
    J = v.J;
    f = v.f;
    radius = v.radius;
    fresh = v.fresh;
    valley_id = v.id;
    converged_here = v.done;
    target_secant_here = v.target_secant;
  };
  // The waiting valley not yet converged with the lowest promise, if any.
  auto most_promising = [&]() -> const Valley* {
    const Valley* best = nullptr;
    for (const Valley& v : pending)
      if (!v.done && (!best || v.promise < best->promise)) best = &v;
    return best;
  };
  // Leaves the valley the bridge is in for pending[i] (the one it leaves
  // waits in its place).
  auto switch_to = [&](const Valley* v) {
    const Valley next = *v;
    pending[static_cast<size_t>(v - pending.data())] = here();
    go_to(next);
  };

  // 2b. Other valleys of the cheap samples (the cheap scale may rank them
  //     wrongly): each descended at the cheap scale (one Jacobian, then
  //     trust-region steps with Broyden updates, all valleys in each batch)
  //     and evaluated once at the target scale. They wait with the start's:
  //     each target evaluation below goes to the valley whose linear model
  //     promises the lowest objective (optimism under uncertainty: a
  //     promise is tested, and a broken one lowers that valley's rank).
  {
    const int room = o.max_target_evaluations - s.target_evaluations - 1;
    const std::vector<VectorXd> seeds =
        ValleySeeds(p.cheap_samples, u, o.valley_separation, std::min(o.valleys - 1, room));
    if (!seeds.empty()) {
      const size_t per = 2 * n + 1;
      std::vector<std::vector<double>> pts;
      for (const VectorXd& x : seeds) jacobian_points(x, &pts);
      const auto rr = cheap_batch(pts);
      std::vector<Valley> vs(seeds.size());
      std::vector<double> rad(seeds.size(), o.initial_radius);
      for (size_t i = 0; i < seeds.size(); ++i) {
        vs[i].u = seeds[i];
        vs[i].rc = ToVector(rr[i * per]);
        vs[i].J = jacobian_of(rr, pts, i * per + 1);
        vs[i].fresh = true;
        vs[i].radius = o.initial_radius;
      }
      for (int k = 0; k < o.valley_descent_steps; ++k) {
        std::vector<std::vector<double>> trial;
        std::vector<VectorXd> steps;
        for (size_t i = 0; i < vs.size(); ++i) {
          steps.push_back(TrustRegionStep(vs[i].u, vs[i].rc, vs[i].J, rad[i]));
          trial.push_back(ToStd(VectorXd(vs[i].u + steps[i])));
        }
        const auto rt = cheap_batch(trial);
        for (size_t i = 0; i < vs.size(); ++i) {
          const VectorXd rn = ToVector(rt[i]);
          const double sn = steps[i].squaredNorm();
          if (sn <= 0) continue;
          if (o.broyden_updates) {
            vs[i].J += (rn - vs[i].rc - vs[i].J * steps[i]) * steps[i].transpose() / sn;
            vs[i].fresh = false;
          }
          if (rn.squaredNorm() < vs[i].rc.squaredNorm()) {
            vs[i].u += steps[i];
            vs[i].rc = rn;
            rad[i] = std::min(2 * rad[i], 1.0);
          } else {
            rad[i] *= 0.5;
          }
        }
      }
      // A descent that ended in the start's valley or in another's is not
      // a valley of its own.
      std::vector<Valley> own;
      for (Valley& v : vs) {
        bool far = (v.u - u).norm() > o.valley_separation;
        for (const Valley& w : own) far = far && (v.u - w.u).norm() > o.valley_separation;
        s.cheap_valleys.push_back(ToStd(v.u));
        if (!far) continue;
        v.id = static_cast<int>(s.cheap_valleys.size()) - 1;
        own.push_back(std::move(v));
      }
      if (!own.empty()) {
        std::vector<TargetPoint> tp;
        for (const Valley& v : own) tp.push_back({ToStd(v.u), 0});
        const auto rt = Residuals(p.target(tp), "target-scale");
        for (size_t i = 0; i < own.size(); ++i) {
          ++s.target_evaluations;
          own[i].r = ToVector(rt[i]);
          own[i].f = own[i].r.squaredNorm();
          promise_of(&own[i]);
          note({s.target_evaluations, ToStd(own[i].u), own[i].f, own[i].promise, radius, false,
                false, "other cheap valley"});
          pending.push_back(own[i]);
        }
      }
    }
  }
  // Where the valley the bridge is in is exhausted: the most promising
  // waiting valley, when it promises clearly less, or merely less while the
  // misfit is above the noise floor (the rule of the probe's jump, below).
  auto explore = [&]() {
    if (pending.empty() || s.target_evaluations >= o.max_target_evaluations) return false;
    const double tol = o.progress_z * sd_diff_at(r);
    const Valley* next = most_promising();
    if (!next) return false;
    const double pr = next->promise;
    const bool above_floor = f - s.noise_objective > tol;
    if (!(f - pr > tol || (pr < f && above_floor))) return false;
    converged_here = true;
    switch_to(next);
    ++s.valleys_explored;
    return true;
  };

  // The valley probe, where the bridge has converged: each flat parameter
  // is run at the cheap scale at values spread over its range, corrected
  // by the cheap-to-target difference at u (output space mapping), the
  // other parameters refitted on the linear model. A candidate clearly
  // better than u, or (for the intervals) as good within the noise, is
  // checked at the cheap scale and then once at the target scale. Returns
  // true when the bridge moved to another valley.
  int probes = 0;
  auto probe = [&]() {
    if (flat_columns(J).empty()) return false;
    if (!fresh) refresh();
    const std::vector<size_t> flat = flat_columns(J);
    if (flat.empty()) return false;
    ++probes;
    for (size_t k : flat)
      if (std::find(s.probed.begin(), s.probed.end(), k) == s.probed.end()) s.probed.push_back(k);
    const VectorXd delta = r - rc_u;
    MatrixXd Jo = J;  // the others' columns: the probed ones held
    for (size_t k : flat) Jo.col(static_cast<Eigen::Index>(k)).setZero();
    std::vector<std::vector<double>> pts;
    for (size_t k : flat)
      for (int i = 0; i < o.probe_points; ++i) {
        const double v = (i + 0.5) / o.probe_points;
        if (std::fabs(v - u(static_cast<Eigen::Index>(k))) < o.jacobian_step) continue;
        std::vector<double> q = ToStd(u);
        q[k] = v;
        pts.push_back(q);
      }
    if (pts.empty()) return false;
    const auto rc = cheap_batch(pts);
    std::vector<VectorXd> cands;
    std::vector<double> preds;
    for (size_t i = 0; i < pts.size(); ++i) {
      const VectorXd q = ToVector(pts[i]), c = ToVector(rc[i]) + delta;
      const VectorXd st = TrustRegionStep(q, c, Jo, 2 * o.initial_radius);
      cands.push_back(q + st);
      preds.push_back((c + Jo * st).squaredNorm());
    }
    const double sd = sd_diff_at(r), tol = o.progress_z * sd;
    const size_t ib =
        static_cast<size_t>(std::min_element(preds.begin(), preds.end()) - preds.begin());
    size_t pick = ib;
    if (preds[ib] >= f - tol) {
      // No better valley in sight: the farthest one as good within the
      // noise, which the intervals must cover if the target agrees.
      double far = -1;
      for (size_t i = 0; i < cands.size(); ++i)
        if (preds[i] <= f + tol && (cands[i] - u).norm() > far) {
          far = (cands[i] - u).norm();
          pick = i;
        }
      if (far < 0) return false;
    }
    const VectorXd cand = cands[pick];
    const auto rcand = cheap_batch({ToStd(cand)});
    const double corrected = (ToVector(rcand[0]) + delta).squaredNorm();
    if (corrected > f + tol || s.target_evaluations >= o.max_target_evaluations) return false;
    const auto pe = Residuals(p.target({{ToStd(cand), 0}}), "target-scale");
    ++s.target_evaluations;
    const VectorXd rt = ToVector(pe[0]);
    const double ft = rt.squaredNorm();
    BridgeIteration it{s.target_evaluations, ToStd(cand), ft, corrected, radius, false, false, ""};
    bool moved = false;
    // Move when clearly better; and also when merely lower while the misfit
    // is still above the noise floor: the valley here is exhausted (the
    // linear model promises nothing), so the budget left is better spent
    // iterating in the other one than stopping (the best objective never
    // rises: the bridge only ever moves down).
    const bool above_floor = f - s.noise_objective > tol;
    if (f - ft > tol || (ft < f && above_floor)) {
      s.alternatives.push_back({ToStd(u), f, f, false});
      u = cand;
      r = rt;
      f = ft;
      refresh();
      radius = o.initial_radius;
      it.accepted = true;
      it.note = "other valley (probe)";
      moved = true;
    } else {
      // One probe point is not that valley's bottom: the others refitted
      // there on the linear model say where it is and how well it fits,
      // and that is what the best must be compared with.
      const VectorXd sa = TrustRegionStep(cand, rt, Jo, 2 * o.initial_radius);
      const double fa = std::min(ft, (rt + Jo * sa).squaredNorm());
      s.alternatives.push_back({ToStd(VectorXd(cand + sa)), ft, fa, false});
      it.note = fa < f + tol ? "probed valley, within the noise" : "probed valley, worse";
    }
    note(it);
    return moved;
  };

  // 3. Noise-aware trust-region iterations, one target evaluation each;
  //    one evaluation kept for the valley probe while a column is flat.
  s.message = "target-scale budget spent";
  const int max_probes = o.probe_points > 0 ? 2 : 0;
  for (;;) {
    const int reserve = probes < max_probes && !flat_columns(J).empty() ? 1 : 0;
    bool converged = false;
    if (s.target_evaluations >= o.max_target_evaluations - reserve) {
      converged = reserve > 0;  // the budget's last one is the probe's
    } else {
      const double sd_diff = sd_diff_at(r);
      const VectorXd step = TrustRegionStep(u, r, J, radius);
      const double predicted = (r + J * step).squaredNorm();
      if (f - predicted <= o.progress_z * sd_diff) {
        // Above the noise floor with a Jacobian from elsewhere: look again
        // where the bridge stands before giving up.
        if (!fresh && f - s.noise_objective > o.progress_z * sd_diff) {
          refresh();
          continue;
        }
        s.message = "the linear model predicts less than the noise";
        converged = true;
      } else if (most_promising() && most_promising()->promise < predicted) {
        switch_to(most_promising());  // a waiting valley promises more
      } else {
        const VectorXd trial = u + step;
        const auto pe = Residuals(p.target({{ToStd(trial), 0}}), "target-scale");
        ++s.target_evaluations;
        const VectorXd rt = ToVector(pe[0]);
        const double ft = rt.squaredNorm();
        BridgeIteration it{
            s.target_evaluations, ToStd(trial), ft, predicted, radius, false, false, ""};
        // Broyden: the secant along the step, when the change it saw is
        // above the noise (below it the update would write noise into J).
        const VectorXd y = rt - r;
        if (o.broyden_updates && y.norm() > noise_norm) {
          J += (y - J * step) * step.transpose() / step.squaredNorm();
          it.broyden = true;
          fresh = false;
          target_secant_here = true;
        }
        if (f - ft > o.progress_z * sd_diff) {
          const double ratio = (f - ft) / std::max(f - predicted, 1e-300);
          u = trial;
          r = rt;
          f = ft;
          it.accepted = true;
          it.note = "progress";
          fresh = false;
          if (ratio > 0.75) radius = std::min(2 * radius, 1.0);
        } else {
          it.note = ft < f ? "within the noise" : "worse";
          radius *= 0.5;
        }
        note(it);
        if (radius < o.min_radius) {
          s.message = "trust region below its minimum";
          converged = true;
        }
      }
    }
    if (!converged) {
      if (s.target_evaluations >= o.max_target_evaluations) break;
      continue;
    }
    if (probes < max_probes && s.target_evaluations < o.max_target_evaluations && probe()) {
      s.message = "target-scale budget spent";
      continue;  // another valley: iterate there
    }
    if (explore()) {
      s.message = "target-scale budget spent";
      continue;
    }
    if (reserve > 0 && s.message == "target-scale budget spent" &&
        s.target_evaluations < o.max_target_evaluations)
      s.message = "target-scale budget spent (the last evaluation kept for a valley probe)";
    break;
  }

  // The lowest evaluated valley is the result; the others are alternatives
  // at their linear model's bottom.
  for (const Valley& v : pending)
    if (v.f < f) {
      switch_to(&v);
      s.message += "; ended in the lowest valley evaluated";
    }
  s.chosen_valley = valley_id;
  // The intervals need the noise and the slopes where the bridge ended: a
  // valley other than the start's has its own packing noise (weak bonds
  // break, strong ones do not: measured in studies/bridge_known_answer.md),
  // and a Jacobian carried there by the cheap descent's secants is not its
  // own (one the target's steps updated is kept: it holds their secants).
  if ((u - ToVector(p.start_unit)).norm() > o.valley_separation) {
    if (s.target_evaluations < o.max_target_evaluations) {
      const auto rep = Residuals(p.target({{ToStd(u), 1}}), "target-scale");
      ++s.target_evaluations;
      note({s.target_evaluations, ToStd(u), Squared(rep[0]), f, radius, false, false,
            "replicate packing at the best"});
      for (size_t i = 0; i < m; ++i) s.noise_difference[i] = rep[0][i] - r(i);
      s.noise_objective = scale2 * Squared(s.noise_difference);
      s.noise_at_best = true;
    } else {
      s.message +=
          "; the noise is the start's (no target evaluation left for a replicate at the best)";
    }
  }
  if (!fresh && !target_secant_here) refresh();
  for (const Valley& v : pending)
    s.alternatives.push_back({ToStd(v.bottom), v.f, v.promise, false});
  s.best_unit = ToStd(u);
  s.best_residuals = ToStd(r);
  s.objective_best = f;
  s.jacobian = ToStd(J);
  s.objective_noise_sd = ObjectiveNoiseSd(s.best_residuals, s.noise_difference, p.blocks);
  s.floor_excess_sd =
      s.objective_noise_sd > 0 ? (s.objective_best - s.noise_objective) / s.objective_noise_sd : 0;
  std::vector<double> residual_noise = s.noise_difference;
  for (double& v : residual_noise) v *= p.noise_scale;
  s.intervals = BridgeIntervals(s.best_unit, s.jacobian, s.best_residuals, residual_noise, p.blocks,
                                o, &s.misfit_inflation);
  // Marginal over the valleys: another valley whose objective the noise
  // cannot tell from the best one's (a two-sided test on the difference of
  // two evaluations at the interval's level) is as likely, so each interval
  // is widened to cover it.
  const double zq = gsl_cdf_ugaussian_Pinv(0.5 + 0.5 * o.interval_level);
  const double sd_best = sd_diff_at(r);
  for (BridgeAlternative& a : s.alternatives) {
    a.within_noise = a.refitted_objective - f <= zq * sd_best;
    if (!a.within_noise) continue;
    for (size_t i = 0; i < n; ++i) {
      BridgeParameterInterval& iv = s.intervals[i];
      if (a.unit[i] < iv.low_unit || a.unit[i] > iv.high_unit) iv.covers_other_valley = true;
      iv.low_unit = std::min(iv.low_unit, a.unit[i]);
      iv.high_unit = std::max(iv.high_unit, a.unit[i]);
      iv.determined = (iv.high_unit - iv.low_unit) <= o.undetermined_fraction;
    }
  }
  return s;
}

}  // namespace demcal
