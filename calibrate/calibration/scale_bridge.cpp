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

namespace {

// One bridge: the state where it stands (point, residuals, Jacobian, trust
// radius) and the valleys it knows, with a method per step of the
// method (docs/calibration.md, "The scale bridge", steps 1-7).
class Bridge {
 public:
  Bridge(const ScaleBridgeProblem& p, const ScaleBridgeOptions& o, const BridgeProgress& progress)
      : p_(p), o_(o), progress_(progress), n_(p.start_unit.size()) {
    for (size_t b : p.blocks) total_ += b;
  }

  ScaleBridgeSummary Run() {
    StartJacobian();
    StartAtTarget();
    RankCheapValleys();
    Iterate();
    Finish();
    return s_;
  }

 private:
  // A valley the bridge knows but does not stand in (a cheap valley, or
  // one it left): its state, to go on from or to report.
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

  void Note(const BridgeIteration& it) {
    s_.iterations.push_back(it);
    if (progress_) progress_(it);
  }

  std::vector<std::vector<double>> CheapBatch(const std::vector<std::vector<double>>& pts) {
    s_.cheap_evaluations += static_cast<int>(pts.size());
    auto r = Residuals(p_.cheap(pts), "cheap-scale");
    if (m_ == 0 && !r.empty()) {
      m_ = r[0].size();
      if (total_ != m_)
        throw std::invalid_argument("scale bridge: the test blocks cover " +
                                    std::to_string(total_) + " residuals of " + std::to_string(m_));
    }
    for (const auto& v : r)
      if (v.size() != m_)
        throw std::runtime_error("scale bridge: the cheap runs disagree in residual count");
    return r;
  }
  std::vector<VectorXd> TargetBatch(const std::vector<TargetPoint>& pts) {
    std::vector<VectorXd> out;
    for (const auto& v : Residuals(p_.target(pts), "target-scale")) {
      if (v.size() != m_)
        throw std::runtime_error("scale bridge: the target scale returned another residual count");
      out.push_back(ToVector(v));
    }
    s_.target_evaluations += static_cast<int>(pts.size());
    return out;
  }

  // The cheap model's Jacobian at u: central differences (one-sided at a
  // bound), u itself first, one batch.
  void JacobianPoints(const VectorXd& u, std::vector<std::vector<double>>* pts) const {
    pts->push_back(ToStd(u));
    for (size_t k = 0; k < n_; ++k) {
      std::vector<double> a = ToStd(u), b = ToStd(u);
      a[k] = std::min(1.0, a[k] + o_.jacobian_step);
      b[k] = std::max(0.0, b[k] - o_.jacobian_step);
      pts->push_back(a);
      pts->push_back(b);
    }
  }
  MatrixXd JacobianOf(const std::vector<std::vector<double>>& r,
                      const std::vector<std::vector<double>>& pts, size_t o0) {
    MatrixXd J(m_, n_);
    for (size_t k = 0; k < n_; ++k) {
      const double h = pts[o0 + 2 * k][k] - pts[o0 + 1 + 2 * k][k];
      if (h <= 0) throw std::runtime_error("scale bridge: a zero-width parameter range");
      for (size_t i = 0; i < m_; ++i) J(i, k) = (r[o0 + 2 * k][i] - r[o0 + 1 + 2 * k][i]) / h;
    }
    ++s_.jacobians;
    return J;
  }
  // A fresh cheap Jacobian where the bridge stands.
  void Refresh() {
    std::vector<std::vector<double>> pts;
    JacobianPoints(u_, &pts);
    const auto rj = CheapBatch(pts);
    J_ = JacobianOf(rj, pts, 1);
    rc_u_ = ToVector(rj[0]);
    fresh_ = true;
    target_secant_here_ = false;
  }

  // s.d. of the difference of two target evaluations at residuals `res`.
  double SdDiffAt(const VectorXd& res) const {
    return std::sqrt(2.0) * ObjectiveNoiseSd(ToStd(res), s_.noise_difference, p_.blocks);
  }
  // The columns that move the residuals by less than the noise over half
  // the range: parameters the bridge cannot see where it stands (a
  // plateau: bonds too strong to break).
  std::vector<size_t> FlatColumns() const {
    std::vector<size_t> flat;
    for (size_t k = 0; k < n_; ++k)
      if (0.5 * J_.col(static_cast<Eigen::Index>(k)).norm() < noise_norm_) flat.push_back(k);
    return flat;
  }

  void PromiseOf(Valley* v) const {
    const VectorXd st = TrustRegionStep(v->u, v->r, v->J, v->radius);
    const double pr = (v->r + v->J * st).squaredNorm();
    v->promise = std::min(v->f, pr);
    v->bottom = pr < v->f ? VectorXd(v->u + st) : v->u;
  }
  Valley Here() const {
    Valley v{u_, r_, rc_u_, J_, f_, radius_, fresh_, valley_id_, converged_, target_secant_here_,
             f_, u_};
    PromiseOf(&v);
    return v;
  }
  void GoTo(const Valley& v) {
    u_ = v.u;
    r_ = v.r;
    rc_u_ = v.rc;
    J_ = v.J;
    f_ = v.f;
    radius_ = v.radius;
    fresh_ = v.fresh;
    valley_id_ = v.id;
    converged_ = v.done;
    target_secant_here_ = v.target_secant;
  }
  // The waiting valley not yet converged with the lowest promise, if any.
  const Valley* MostPromising() const {
    const Valley* best = nullptr;
    for (const Valley& v : pending_)
      if (!v.done && (!best || v.promise < best->promise)) best = &v;
    return best;
  }
  // Leaves the valley the bridge is in for *v (the one it leaves waits in
  // its place).
  void SwitchTo(const Valley* v) {
    const Valley next = *v;
    pending_[static_cast<size_t>(v - pending_.data())] = Here();
    GoTo(next);
  }

  // 1. The cheap Jacobian at the start, with the start.
  void StartJacobian() {
    std::vector<std::vector<double>> pts;
    JacobianPoints(ToVector(p_.start_unit), &pts);
    const auto r = CheapBatch(pts);
    J_ = JacobianOf(r, pts, 1);
    s_.cheap_start_residuals = r[0];
    s_.cheap_objective_start = Squared(r[0]);
    rc_u_ = ToVector(r[0]);
  }

  // 2. The start at the target scale on the calibration's packing and on
  //    the replicate (the noise sample).
  void StartAtTarget() {
    const auto start = TargetBatch({{p_.start_unit, 0}, {p_.start_unit, 1}});
    s_.noise_difference = ToStd(VectorXd(start[1] - start[0]));
    noise_norm_ = std::sqrt(Squared(s_.noise_difference));
    s_.noise_objective = scale2_ * Squared(s_.noise_difference);
    s_.start_residuals = ToStd(start[0]);
    s_.objective_start = Squared(s_.start_residuals);
    u_ = ToVector(p_.start_unit);
    r_ = start[0];
    f_ = s_.objective_start;
    radius_ = o_.initial_radius;
    Note({1, p_.start_unit, f_, f_, radius_, true, false, "start"});
    Note({2, p_.start_unit, Squared(ToStd(start[1])), f_, radius_, false, false,
          "replicate packing"});
  }

  // 2b. Other valleys of the cheap samples (the cheap scale may rank them
  //     wrongly): each descended at the cheap scale (one Jacobian, then
  //     trust-region steps with Broyden updates, all valleys in each batch)
  //     and evaluated once at the target scale. They wait with the start's:
  //     each target evaluation goes to the valley whose linear model
  //     promises the lowest objective (optimism under uncertainty: a
  //     promise is tested, and a broken one lowers that valley's rank).
  void RankCheapValleys() {
    // At most half the budget left goes to ranking, and one evaluation is
    // always left for a step.
    const int left = o_.max_target_evaluations - s_.target_evaluations;
    const int room = std::min(left - 1, left / 2);
    const std::vector<VectorXd> seeds =
        ValleySeeds(p_.cheap_samples, u_, o_.valley_separation, std::min(o_.valleys - 1, room));
    if (seeds.empty()) return;
    const size_t per = 2 * n_ + 1;
    std::vector<std::vector<double>> pts;
    for (const VectorXd& x : seeds) JacobianPoints(x, &pts);
    const auto rr = CheapBatch(pts);
    std::vector<Valley> vs(seeds.size());
    std::vector<double> rad(seeds.size(), o_.initial_radius);
    for (size_t i = 0; i < seeds.size(); ++i) {
      vs[i].u = seeds[i];
      vs[i].rc = ToVector(rr[i * per]);
      vs[i].J = JacobianOf(rr, pts, i * per + 1);
      vs[i].fresh = true;
      vs[i].radius = o_.initial_radius;
    }
    for (int k = 0; k < o_.valley_descent_steps; ++k) {
      std::vector<std::vector<double>> trial;
      std::vector<VectorXd> steps;
      for (size_t i = 0; i < vs.size(); ++i) {
        steps.push_back(TrustRegionStep(vs[i].u, vs[i].rc, vs[i].J, rad[i]));
        trial.push_back(ToStd(VectorXd(vs[i].u + steps[i])));
      }
      const auto rt = CheapBatch(trial);
      for (size_t i = 0; i < vs.size(); ++i) {
        const VectorXd rn = ToVector(rt[i]);
        const double sn = steps[i].squaredNorm();
        if (sn <= 0) continue;
        if (o_.broyden_updates) {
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
    // A descent that ended in the start's valley or in another's is not a
    // valley of its own.
    std::vector<Valley> own;
    for (Valley& v : vs) {
      bool far = (v.u - u_).norm() > o_.valley_separation;
      for (const Valley& w : own) far = far && (v.u - w.u).norm() > o_.valley_separation;
      s_.cheap_valleys.push_back(ToStd(v.u));
      if (!far) continue;
      v.id = static_cast<int>(s_.cheap_valleys.size()) - 1;
      own.push_back(std::move(v));
    }
    if (own.empty()) return;
    std::vector<TargetPoint> tp;
    for (const Valley& v : own) tp.push_back({ToStd(v.u), 0});
    const int first = s_.target_evaluations;
    const auto rt = TargetBatch(tp);
    for (size_t i = 0; i < own.size(); ++i) {
      own[i].r = rt[i];
      own[i].f = own[i].r.squaredNorm();
      PromiseOf(&own[i]);
      Note({first + static_cast<int>(i) + 1, ToStd(own[i].u), own[i].f, own[i].promise, radius_,
            false, false, "other cheap valley"});
      pending_.push_back(own[i]);
    }
  }

  // Where the valley the bridge is in is exhausted: the most promising
  // waiting valley, when it promises clearly less, or merely less while the
  // misfit is above the noise floor (the rule of the probe's jump, below).
  bool Explore() {
    if (pending_.empty() || s_.target_evaluations >= o_.max_target_evaluations) return false;
    const double tol = o_.progress_z * SdDiffAt(r_);
    const Valley* next = MostPromising();
    if (!next) return false;
    const double pr = next->promise;
    const bool above_floor = f_ - s_.noise_objective > tol;
    if (!(f_ - pr > tol || (pr < f_ && above_floor))) return false;
    converged_ = true;
    SwitchTo(next);
    ++s_.valleys_explored;
    return true;
  }

  // The valley probe, where the bridge has converged: each flat parameter
  // is run at the cheap scale at values spread over its range, corrected
  // by the cheap-to-target difference at u (output space mapping), the
  // other parameters refitted on the linear model. A candidate clearly
  // better than u, or (for the intervals) as good within the noise, is
  // checked at the cheap scale and then once at the target scale. Returns
  // true when the bridge moved to another valley.
  bool Probe() {
    if (FlatColumns().empty()) return false;
    if (!fresh_) Refresh();
    const std::vector<size_t> flat = FlatColumns();
    if (flat.empty()) return false;
    ++probes_;
    for (size_t k : flat)
      if (std::find(s_.probed.begin(), s_.probed.end(), k) == s_.probed.end())
        s_.probed.push_back(k);
    const VectorXd delta = r_ - rc_u_;
    MatrixXd Jo = J_;  // the others' columns: the probed ones held
    for (size_t k : flat) Jo.col(static_cast<Eigen::Index>(k)).setZero();
    std::vector<std::vector<double>> pts;
    for (size_t k : flat)
      for (int i = 0; i < o_.probe_points; ++i) {
        const double v = (i + 0.5) / o_.probe_points;
        if (std::fabs(v - u_(static_cast<Eigen::Index>(k))) < o_.jacobian_step) continue;
        std::vector<double> q = ToStd(u_);
        q[k] = v;
        pts.push_back(q);
      }
    if (pts.empty()) return false;
    const auto rc = CheapBatch(pts);
    std::vector<VectorXd> cands;
    std::vector<double> preds;
    for (size_t i = 0; i < pts.size(); ++i) {
      const VectorXd q = ToVector(pts[i]), c = ToVector(rc[i]) + delta;
      const VectorXd st = TrustRegionStep(q, c, Jo, 2 * o_.initial_radius);
      cands.push_back(q + st);
      preds.push_back((c + Jo * st).squaredNorm());
    }
    const double sd = SdDiffAt(r_), tol = o_.progress_z * sd;
    const size_t ib =
        static_cast<size_t>(std::min_element(preds.begin(), preds.end()) - preds.begin());
    size_t pick = ib;
    if (preds[ib] >= f_ - tol) {
      // No better valley in sight: the farthest one as good within the
      // noise, which the intervals must cover if the target agrees.
      double far = -1;
      for (size_t i = 0; i < cands.size(); ++i)
        if (preds[i] <= f_ + tol && (cands[i] - u_).norm() > far) {
          far = (cands[i] - u_).norm();
          pick = i;
        }
      if (far < 0) return false;
    }
    const VectorXd cand = cands[pick];
    const auto rcand = CheapBatch({ToStd(cand)});
    const double corrected = (ToVector(rcand[0]) + delta).squaredNorm();
    if (corrected > f_ + tol || s_.target_evaluations >= o_.max_target_evaluations) return false;
    const VectorXd rt = TargetBatch({{ToStd(cand), 0}})[0];
    const double ft = rt.squaredNorm();
    BridgeIteration it{
        s_.target_evaluations, ToStd(cand), ft, corrected, radius_, false, false, ""};
    bool moved = false;
    // Move when clearly better; and also when merely lower while the misfit
    // is still above the noise floor: the valley here is exhausted (the
    // linear model promises nothing), so the budget left is better spent
    // iterating in the other one than stopping (the best objective never
    // rises: the bridge only ever moves down).
    const bool above_floor = f_ - s_.noise_objective > tol;
    if (f_ - ft > tol || (ft < f_ && above_floor)) {
      s_.alternatives.push_back({ToStd(u_), f_, f_, false});
      u_ = cand;
      r_ = rt;
      f_ = ft;
      Refresh();
      radius_ = o_.initial_radius;
      it.accepted = true;
      it.note = "other valley (probe)";
      moved = true;
    } else {
      // One probe point is not that valley's bottom: the others refitted
      // there on the linear model say where it is and how well it fits,
      // and that is what the best must be compared with.
      const VectorXd sa = TrustRegionStep(cand, rt, Jo, 2 * o_.initial_radius);
      const double fa = std::min(ft, (rt + Jo * sa).squaredNorm());
      s_.alternatives.push_back({ToStd(VectorXd(cand + sa)), ft, fa, false});
      it.note = fa < f_ + tol ? "probed valley, within the noise" : "probed valley, worse";
    }
    Note(it);
    return moved;
  }

  // One trust-region step at the target scale from where the bridge stands.
  // Returns true when the valley is converged (the step is inside the
  // noise, or the radius below its minimum).
  bool Step() {
    const double sd_diff = SdDiffAt(r_);
    const VectorXd step = TrustRegionStep(u_, r_, J_, radius_);
    const double predicted = (r_ + J_ * step).squaredNorm();
    if (f_ - predicted <= o_.progress_z * sd_diff) {
      // Above the noise floor with a Jacobian from elsewhere: look again
      // where the bridge stands before giving up.
      if (!fresh_ && f_ - s_.noise_objective > o_.progress_z * sd_diff) {
        Refresh();
        return false;
      }
      s_.message = "the linear model predicts less than the noise";
      return true;
    }
    if (const Valley* v = MostPromising(); v && v->promise < predicted) {
      SwitchTo(v);  // a waiting valley promises more
      return false;
    }
    const VectorXd trial = u_ + step;
    const VectorXd rt = TargetBatch({{ToStd(trial), 0}})[0];
    const double ft = rt.squaredNorm();
    BridgeIteration it{
        s_.target_evaluations, ToStd(trial), ft, predicted, radius_, false, false, ""};
    // Broyden: the secant along the step, when the change it saw is above
    // the noise (below it the update would write noise into J).
    const VectorXd y = rt - r_;
    if (o_.broyden_updates && y.norm() > noise_norm_) {
      J_ += (y - J_ * step) * step.transpose() / step.squaredNorm();
      it.broyden = true;
      fresh_ = false;
      target_secant_here_ = true;
    }
    if (f_ - ft > o_.progress_z * sd_diff) {
      const double ratio = (f_ - ft) / std::max(f_ - predicted, 1e-300);
      u_ = trial;
      r_ = rt;
      f_ = ft;
      it.accepted = true;
      it.note = "progress";
      fresh_ = false;
      if (ratio > 0.75) radius_ = std::min(2 * radius_, 1.0);
    } else {
      it.note = ft < f_ ? "within the noise" : "worse";
      // Half the step taken, not half the radius: a step shorter than the
      // radius would otherwise come back unchanged and spend a target
      // evaluation on the same point.
      radius_ = 0.5 * std::min(radius_, step.norm());
    }
    Note(it);
    if (radius_ < o_.min_radius) {
      s_.message = "trust region below its minimum";
      return true;
    }
    return false;
  }

  // 3. Noise-aware trust-region iterations, one target evaluation each;
  //    one evaluation kept for the valley probe while a column is flat;
  //    where a valley is exhausted, the probe, then a waiting valley.
  void Iterate() {
    s_.message = "target-scale budget spent";
    const int max_probes = o_.probe_points > 0 ? 2 : 0;
    for (;;) {
      const int reserve = probes_ < max_probes && !FlatColumns().empty() ? 1 : 0;
      bool converged;
      if (s_.target_evaluations >= o_.max_target_evaluations - reserve)
        converged = reserve > 0;  // the budget's last one is the probe's
      else
        converged = Step();
      if (!converged) {
        if (s_.target_evaluations >= o_.max_target_evaluations) break;
        continue;
      }
      if (probes_ < max_probes && s_.target_evaluations < o_.max_target_evaluations && Probe()) {
        s_.message = "target-scale budget spent";
        continue;  // another valley: iterate there
      }
      if (Explore()) {
        s_.message = "target-scale budget spent";
        continue;
      }
      if (reserve > 0 && s_.message == "target-scale budget spent" &&
          s_.target_evaluations < o_.max_target_evaluations)
        s_.message = "target-scale budget spent (the last evaluation kept for a valley probe)";
      break;
    }
  }

  // The lowest evaluated valley is the result, with its own noise and
  // slopes; the others are alternatives at their linear model's bottom,
  // and the intervals cover those the noise cannot tell from the best.
  void Finish() {
    for (const Valley& v : pending_)
      if (v.f < f_) {
        SwitchTo(&v);
        s_.message += "; ended in the lowest valley evaluated";
      }
    s_.chosen_valley = valley_id_;
    // A valley other than the start's has its own packing noise (weak bonds
    // break, strong ones do not: measured in studies/bridge_known_answer.md),
    // and a Jacobian carried there by the cheap descent's secants is not its
    // own (one the target's steps updated is kept: it holds their secants).
    if ((u_ - ToVector(p_.start_unit)).norm() > o_.valley_separation) {
      if (s_.target_evaluations < o_.max_target_evaluations) {
        const VectorXd rep = TargetBatch({{ToStd(u_), 1}})[0];
        Note({s_.target_evaluations, ToStd(u_), Squared(ToStd(rep)), f_, radius_, false, false,
              "replicate packing at the best"});
        s_.noise_difference = ToStd(VectorXd(rep - r_));
        s_.noise_objective = scale2_ * Squared(s_.noise_difference);
        s_.noise_at_best = true;
      } else {
        s_.message +=
            "; the noise is the start's (no target evaluation left for a replicate at the best)";
      }
    }
    if (!fresh_ && !target_secant_here_) Refresh();
    for (const Valley& v : pending_)
      s_.alternatives.push_back({ToStd(v.bottom), v.f, v.promise, false});
    s_.best_unit = ToStd(u_);
    s_.best_residuals = ToStd(r_);
    s_.objective_best = f_;
    s_.jacobian = ToStd(J_);
    s_.objective_noise_sd = ObjectiveNoiseSd(s_.best_residuals, s_.noise_difference, p_.blocks);
    s_.floor_excess_sd = s_.objective_noise_sd > 0
                             ? (s_.objective_best - s_.noise_objective) / s_.objective_noise_sd
                             : 0;
    std::vector<double> residual_noise = s_.noise_difference;
    for (double& v : residual_noise) v *= p_.noise_scale;
    s_.intervals = BridgeIntervals(s_.best_unit, s_.jacobian, s_.best_residuals, residual_noise,
                                   p_.blocks, o_, &s_.misfit_inflation);
    // Marginal over the valleys: another valley whose objective the noise
    // cannot tell from the best one's (a two-sided test on the difference
    // of two evaluations at the interval's level) is as likely, so each
    // interval is widened to cover it.
    const double zq = gsl_cdf_ugaussian_Pinv(0.5 + 0.5 * o_.interval_level);
    const double sd_best = SdDiffAt(r_);
    for (BridgeAlternative& a : s_.alternatives) {
      a.within_noise = a.refitted_objective - f_ <= zq * sd_best;
      if (!a.within_noise) continue;
      for (size_t i = 0; i < n_; ++i) {
        BridgeParameterInterval& iv = s_.intervals[i];
        if (a.unit[i] < iv.low_unit || a.unit[i] > iv.high_unit) iv.covers_other_valley = true;
        iv.low_unit = std::min(iv.low_unit, a.unit[i]);
        iv.high_unit = std::max(iv.high_unit, a.unit[i]);
        iv.determined = (iv.high_unit - iv.low_unit) <= o_.undetermined_fraction;
      }
    }
  }

  const ScaleBridgeProblem& p_;
  const ScaleBridgeOptions& o_;
  const BridgeProgress& progress_;
  const size_t n_;    // free parameters
  size_t m_ = 0;      // residuals per point, set by the first cheap batch
  size_t total_ = 0;  // residuals the test blocks cover
  const double scale2_ = p_.noise_scale * p_.noise_scale;
  ScaleBridgeSummary s_;
  // Where the bridge stands.
  VectorXd u_, r_, rc_u_;  // point, target residuals, cheap residuals where J was made
  MatrixXd J_;
  double f_ = 0, radius_ = 0, noise_norm_ = 0;
  bool fresh_ = true;                // J is the cheap model's at u (no Broyden update since)
  bool target_secant_here_ = false;  // a target step's Broyden update is in J
  bool converged_ = false;
  int valley_id_ = -1;  // the cheap valley it stands in (-1: the start's)
  int probes_ = 0;
  std::vector<Valley> pending_;
};

}  // namespace

ScaleBridgeSummary BridgeScales(const ScaleBridgeProblem& p, const ScaleBridgeOptions& o,
                                const BridgeProgress& progress) {
  std::string err;
  if (!o.IsValid(&err)) throw std::invalid_argument(err);
  if (!p.cheap || !p.target) throw std::invalid_argument("scale bridge: a model is missing");
  if (!(p.noise_scale > 0)) throw std::invalid_argument("scale bridge: noise_scale must be > 0");
  return Bridge(p, o, progress).Run();
}

}  // namespace demcal
