// The calibration's parameter space and optimisers on problems with known
// minima (no DEM): coordinates, bounds checks, Ceres LM with batched
// forward-difference Jacobians, NLopt global methods, target stop, failures.
#include <catch2/catch.hpp>
#include <cmath>
#include <random>
#include <set>

#include "calibrate/optimizer.h"
#include "calibrate/parameter_space.h"

using namespace demcal;
using Catch::Matchers::Contains;

namespace {
// Residuals r_i = y_i - a exp(-b t_i) for data made with a = 2, b = 3 in a
// box mapped to [0,1]: a in [0.5, 4] (u = (a - 0.5) / 3.5), b in [0.5, 6].
std::vector<double> ExpResiduals(const std::vector<double>& u, double noise_seed = 0) {
  const double a = 0.5 + 3.5 * u[0], b = 0.5 + 5.5 * u[1];
  std::vector<double> r;
  std::mt19937 rng(static_cast<unsigned>(noise_seed));
  std::normal_distribution<double> n(0, 1);
  for (int i = 0; i < 20; ++i) {
    const double t = i / 19.0;
    double y = 2 * std::exp(-3 * t);
    if (noise_seed > 0) y += 0.002 * n(rng);
    r.push_back(y - a * std::exp(-b * t));
  }
  return r;
}

PointEvaluation Eval(const std::vector<double>& r) {
  PointEvaluation e;
  e.ok = true;
  e.residuals = r;
  for (double v : r) e.objective += v * v;
  return e;
}
}  // namespace

TEST_CASE("parameter space maps free parameters to unit coordinates", "[calibrate]") {
  ParameterSpace s = DefaultParameterSpace();
  s.SetFree({"clay.friction", "clay.effective_modulus"});
  REQUIRE(s.FreeCount() == 2);
  const CalibrationParameter* e = s.Find("clay.effective_modulus");
  REQUIRE(e->log_scale);
  // Log scale: the geometric mean of the bounds sits at u = 0.5.
  const double gm = std::sqrt(e->lower * e->upper);
  const auto u = s.ToUnit({0.3, gm});
  CHECK(u[1] == Approx(0.5).margin(1e-12));
  const auto back = s.FromUnit(u);
  CHECK(back[0] == Approx(0.3));
  CHECK(back[1] == Approx(gm));
  // Fixed as the study did: kappa* and lambda-bar keep their values.
  CHECK(s.Find("clay.stiffness_ratio")->value == 1.5);
  CHECK(!s.Find("clay.stiffness_ratio")->free);
  CHECK(s.Find("clay.bond_radius_multiplier")->value == 1.0);
  std::string err;
  CHECK(s.IsValid(&err));
}

TEST_CASE("pinned values survive the unit round trip bit for bit", "[calibrate]") {
  ParameterSpace s = DefaultParameterSpace();
  s.SetFree({"clay.friction", "clay.bond_tensile_strength"});
  // Values a calibration wrote; the log map moves some of them by an ulp
  // (the seed's calibrated bond strength is one).
  const std::vector<double> strengths = {269942.47670834034, 123456.789, 3.3e5, 987654.321,
                                         54321.0123};
  int moved = 0;
  for (double x : strengths) {
    ParameterSpace p = s;
    p.SetFreeValues({0.31711, x});
    const auto u = p.ToUnit(p.FreeValues());
    if (p.FromUnit(u)[1] != x) ++moved;
    p.PinFreeValues();
    const auto exact = p.FromUnit(u);
    CHECK(exact[0] == 0.31711);
    CHECK(exact[1] == x);
    // Any other coordinate maps as before (a step is a step).
    std::vector<double> step = u;
    step[1] += 1e-3;
    CHECK(p.FromUnit(step)[1] == s.FromUnit(step)[1]);
    CHECK(p.FromUnit(step)[0] == 0.31711);
  }
  CHECK(moved > 0);  // else the test would not test the pin
}

TEST_CASE("parameter space errors name the parameter", "[calibrate][inputs]") {
  ParameterSpace s = DefaultParameterSpace();
  CHECK_THROWS_WITH(s.SetFree({"clay.fricton"}),
                    Contains("unknown calibration parameter") && Contains("clay.fricton"));
  s.Find("clay.friction")->value = 2.0;  // outside [0.05, 1.5]
  std::string err;
  CHECK(!s.IsValid(&err));
  CHECK_THAT(err, Contains("clay.friction") && Contains("outside its bounds"));
  CalibrationParameter p;
  CHECK(!LookupParameter("clay.nonsense", &p));
  CHECK(LookupParameter("interface.grid_soil_friction", &p));
}

TEST_CASE("Ceres LM finds the least-squares minimum with batched Jacobians", "[calibrate]") {
  std::vector<size_t> batch_sizes;
  BatchEvaluator ev = [&](const std::vector<std::vector<double>>& pts) {
    batch_sizes.push_back(pts.size());
    std::vector<PointEvaluation> out;
    for (const auto& u : pts) out.push_back(Eval(ExpResiduals(u)));
    return out;
  };
  OptimizerOptions o;
  o.global = "none";
  o.local = "ceres";
  o.ceres_iterations = 30;
  o.derivative_step = 1e-4;
  o.function_tolerance = 1e-12;
  const auto s = Minimize(ev, {0.2, 0.2}, o);
  const double a = 0.5 + 3.5 * s.best_unit[0], b = 0.5 + 5.5 * s.best_unit[1];
  CHECK(a == Approx(2.0).epsilon(1e-3));
  CHECK(b == Approx(3.0).epsilon(1e-3));
  CHECK(s.best_objective < 1e-10);
  CHECK(s.best_objective < s.start_objective);
  // The summary's Jacobian is the fit's own, at the point it was taken:
  // dr_i/du = -3.5 e^(-b t) and 3.5 a t e^(-b t) x 5.5 (forward
  // differences of step 1e-4).
  REQUIRE(s.jacobian.size() == 20u * 2u);
  REQUIRE(s.jacobian_unit.size() == 2u);
  const double ja = 0.5 + 3.5 * s.jacobian_unit[0], jb = 0.5 + 5.5 * s.jacobian_unit[1];
  CHECK(ja == Approx(2.0).epsilon(1e-2));
  for (int i = 0; i < 20; ++i) {
    const double t = i / 19.0;
    CHECK(s.jacobian[i * 2] == Approx(-3.5 * std::exp(-jb * t)).margin(1e-3));
    CHECK(s.jacobian[i * 2 + 1] == Approx(5.5 * ja * t * std::exp(-jb * t)).margin(2e-3));
  }
  // The Jacobian's two columns arrive as one batch (run in parallel).
  CHECK(std::count(batch_sizes.begin(), batch_sizes.end(), 2u) >= 1);
  CHECK(s.evaluations == static_cast<int>(s.history.size()));
}

TEST_CASE("NLopt global methods then a polish reach the minimum under noise", "[calibrate]") {
  for (const std::string global : {"crs2", "direct", "isres", "mlsl"}) {
    BatchEvaluator ev = [&](const std::vector<std::vector<double>>& pts) {
      std::vector<PointEvaluation> out;
      for (const auto& u : pts) out.push_back(Eval(ExpResiduals(u, 7)));
      return out;
    };
    OptimizerOptions o;
    o.global = global;
    o.global_evaluations = 60;
    o.local = "ceres";
    o.ceres_iterations = 20;
    o.derivative_step = 0.01;  // the noise is common to all points (CRN)
    const auto s = Minimize(ev, {0.9, 0.9}, o);
    const double a = 0.5 + 3.5 * s.best_unit[0], b = 0.5 + 5.5 * s.best_unit[1];
    INFO(global << ": " << s.global_message << " / " << s.local_message);
    CHECK(a == Approx(2.0).epsilon(0.02));
    CHECK(b == Approx(3.0).epsilon(0.03));
  }
}

TEST_CASE("derivative-free local methods and the target stop", "[calibrate]") {
  int calls = 0;
  BatchEvaluator ev = [&](const std::vector<std::vector<double>>& pts) {
    std::vector<PointEvaluation> out;
    for (const auto& u : pts) {
      ++calls;
      out.push_back(Eval(ExpResiduals(u)));
    }
    return out;
  };
  OptimizerOptions o;
  o.global = "none";
  o.local = "bobyqa";
  o.local_evaluations = 200;
  auto s = Minimize(ev, {0.2, 0.2}, o);
  CHECK(0.5 + 3.5 * s.best_unit[0] == Approx(2.0).epsilon(0.01));
  o.local = "sbplx";
  s = Minimize(ev, {0.2, 0.2}, o);
  CHECK(0.5 + 3.5 * s.best_unit[0] == Approx(2.0).epsilon(0.02));
  // Starting at the answer with a target: one evaluation, no search.
  calls = 0;
  o.global = "crs2";
  o.target_objective = 1e-6;
  s = Minimize(ev, {1.5 / 3.5, 2.5 / 5.5}, o);
  CHECK(calls == 1);
  CHECK(s.local_message == "target objective reached; no polish");
}

TEST_CASE("failed points are avoided, and all-failed is an error", "[calibrate]") {
  // Points with u0 > 0.6 "blow up".
  BatchEvaluator ev = [&](const std::vector<std::vector<double>>& pts) {
    std::vector<PointEvaluation> out;
    for (const auto& u : pts) {
      PointEvaluation e = Eval(ExpResiduals(u));
      if (u[0] > 0.6) e = PointEvaluation{false, {}, 0, "blow-up"};
      out.push_back(e);
    }
    return out;
  };
  OptimizerOptions o;
  o.global = "crs2";
  o.global_evaluations = 40;
  o.local = "ceres";
  o.derivative_step = 1e-4;
  const auto s = Minimize(ev, {0.1, 0.1}, o);
  CHECK(s.best_unit[0] <= 0.6);
  CHECK(0.5 + 3.5 * s.best_unit[0] == Approx(2.0).epsilon(0.02));
  BatchEvaluator bad = [](const std::vector<std::vector<double>>& pts) {
    return std::vector<PointEvaluation>(pts.size(), PointEvaluation{false, {}, 0, "boom"});
  };
  o.global = "none";
  CHECK_THROWS_WITH(Minimize(bad, {0.1, 0.1}, o), Contains("boom"));
  OptimizerOptions wrong;
  wrong.global = "pso";
  std::string err;
  CHECK(!wrong.IsValid(&err));
  CHECK_THAT(err, Contains("pso"));
}

TEST_CASE("Ceres with a frozen Jacobian: one evaluation per iteration, exact on a linear model",
          "[calibrate]") {
  // r = A u - b with the minimum at u* = (0.3, 0.7) inside the box.
  const std::vector<std::vector<double>> A = {{1, 0}, {0, 2}, {1, 1}, {2, -1}};
  const std::vector<double> us = {0.3, 0.7};
  auto residuals = [&](const std::vector<double>& u) {
    std::vector<double> r;
    for (const auto& row : A) r.push_back(row[0] * (u[0] - us[0]) + row[1] * (u[1] - us[1]));
    return r;
  };
  std::set<std::vector<double>> distinct;  // repeats are journal hits in the DEM loop
  BatchEvaluator ev = [&](const std::vector<std::vector<double>>& pts) {
    std::vector<PointEvaluation> out;
    for (const auto& p : pts) {
      distinct.insert(p);
      out.push_back(Eval(residuals(p)));
    }
    return out;
  };
  OptimizerOptions o;
  o.global = "none";
  o.ceres_iterations = 8;
  o.function_tolerance = 1e-12;
  for (const auto& row : A)
    o.frozen_jacobian.insert(o.frozen_jacobian.end(), row.begin(), row.end());
  const OptimizerSummary s = Minimize(ev, {0.5, 0.5}, o);
  CHECK(s.best_unit[0] == Approx(0.3).margin(1e-4));
  CHECK(s.best_unit[1] == Approx(0.7).margin(1e-4));
  // The start and one point per iteration: no finite differences.
  CHECK(distinct.size() <= 1 + 8);
  CHECK(s.jacobian.empty());  // the caller's own, not the fit's
  o.frozen_jacobian.pop_back();
  CHECK_THROWS_AS(Minimize(ev, {0.5, 0.5}, o), std::invalid_argument);
}

TEST_CASE("Ceres with a frozen secant Jacobian: Broyden updates follow a curved response",
          "[calibrate]") {
  // r_i = c_i (h(u0) - h(u0*)) + d_i (u1 - u1*), h(u) = 1 - exp(-3u): a
  // saturating response, like a diagnosis candidate whose fingerprint is a
  // finite difference from the neutral value. The frozen column is that
  // secant over [0, 0.3]; at the truth u0* = 0.8 the local slope is 7x
  // smaller, so frozen steps fall short and each LM iteration creeps; the
  // rank-one updates make the column the local secant (superlinear).
  auto h = [](double u) { return 1 - std::exp(-3 * u); };
  const std::vector<double> c = {1, 2, 0.5, 1.5}, d = {0.3, -1, 1, 0.2};
  const std::vector<double> us = {0.8, 0.6};
  auto residuals = [&](const std::vector<double>& u) {
    std::vector<double> r;
    for (size_t i = 0; i < c.size(); ++i)
      r.push_back(c[i] * (h(u[0]) - h(us[0])) + d[i] * (u[1] - us[1]));
    return r;
  };
  BatchEvaluator ev = [&](const std::vector<std::vector<double>>& pts) {
    std::vector<PointEvaluation> out;
    for (const auto& p : pts) out.push_back(Eval(residuals(p)));
    return out;
  };
  OptimizerOptions o;
  o.global = "none";
  o.ceres_iterations = 8;
  o.function_tolerance = 1e-12;
  const double secant = (h(0.3) - h(0)) / 0.3;
  for (size_t i = 0; i < c.size(); ++i) {
    o.frozen_jacobian.push_back(c[i] * secant);
    o.frozen_jacobian.push_back(d[i]);
  }
  o.broyden_updates = false;
  const OptimizerSummary frozen = Minimize(ev, {0.0, 0.5}, o);
  o.broyden_updates = true;
  const OptimizerSummary updated = Minimize(ev, {0.0, 0.5}, o);
  INFO("u0 frozen " << frozen.best_unit[0] << ", Broyden " << updated.best_unit[0]);
  CHECK(std::abs(frozen.best_unit[0] - us[0]) > 0.1);
  CHECK(std::abs(updated.best_unit[0] - us[0]) < 0.005);
  CHECK(updated.best_objective < 0.01 * frozen.best_objective);
  CHECK(updated.evaluations <= frozen.evaluations + 1);  // no finite differences
}
