// The scale bridge's numerics (calibrate/calibration/scale_bridge.h) on an
// analytic two-fidelity model with DEM-like noise: a cheap model that is
// biased (stronger, its parameters shifted) and noisier, a target model
// whose packing noise is a smooth random curve per test (correlated along
// the curve, as a packing's luck is), recordings with their own packing.
// Checks that the bridge finds the target's truth in few evaluations, that
// its 95% intervals cover the truth about 95% of the time (an
// overconfident interval fails here), that steps inside the noise are not
// taken, and its bad input.
#include <Eigen/Dense>
#include <catch2/catch.hpp>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <random>
#include <string>

#include "calibrate/calibration/calibration_config.h"
#include "calibrate/calibration/calibration_stages.h"
#include "calibrate/calibration/scale_bridge.h"
#include "runs/files/calibration_file.h"
#include "runs/jobs/synthetic_lab.h"
#include "test_files.h"

using namespace demcal;
using Catch::Matchers::Contains;

namespace {

constexpr int kTests = 4, kPoints = 12;
constexpr double kFoldDelay = 0.11, kFoldCheapDelay = 0.02, kFoldSoften = 0.3;
const double kSigma3[kTests] = {0.5, 1.0, 2.0, 3.0};

// Curve of test t at unit point u (three parameters: strength, its pressure
// exponent, the strain at which it is mobilised). Bonded: the second
// parameter is instead a bond strength whose cohesion-like share saturates
// at 0.6 (above it no bond breaks: a plateau the Jacobian cannot see
// across, as in the DEM's strong-bond valley), the exponent fixed.
// Ridge: the bond's share is friction-like (it scales with the pressure as
// the first parameter's does), so weak bonds with more friction fit exactly
// as well as strong ones with less: two valleys the curves cannot tell apart.
// Fold: two valleys of the bond (0.3 and 0.85 give the same strength, a
// hill of stronger bonds between), but strong bonds also delay the
// mobilisation, so there the third parameter is pressed to its lower bound
// and still cannot fit: a valley worse than the truth's at the target
// scale, which the cheap scale (whose weak bonds soften, `soften`) ranks
// first, as the DEM's scale 3 ranked its strong-bond valley.
enum class Form { kPlain, kBonded, kRidge, kFold };
double Curve(const std::vector<double>& u, int t, double x, Form form = Form::kPlain,
             bool cheap = false) {
  const double p = std::pow(kSigma3[t], 0.85), bond = 0.4 * std::min(u[1], 0.6);
  double mobilised = 0.01 + 0.03 * u[2];
  double strength = form == Form::kBonded  ? (0.5 + u[0]) * p + bond
                    : form == Form::kRidge ? (0.5 + u[0] + bond) * p
                                           : (0.5 + u[0]) * std::pow(kSigma3[t], 0.7 + 0.3 * u[1]);
  if (form == Form::kFold) {
    const double hill = (u[1] - 0.575) / 0.275;
    strength = (0.5 + u[0]) * p + 0.3 * std::exp(-2 * hill * hill);
    mobilised += (cheap ? kFoldCheapDelay : kFoldDelay) * std::max(0.0, u[1] - 0.6);
    if (cheap) strength *= 1 - kFoldSoften * std::max(0.0, 0.6 - u[1]) / 0.3 * x / 0.15;
  }
  return strength * (1 - std::exp(-x / mobilised));
}

// A packing's share: a + b x / x_max per test, a and b ~ N(0, sd) from the seed.
double Packing(uint64_t seed, int t, double x, double sd) {
  std::mt19937_64 g(seed * 1000003u + t);
  std::normal_distribution<double> n(0, sd);
  const double a = n(g), b = n(g);
  return a + b * x / 0.15;
}

double X(int g) { return 0.15 * (g + 1) / kPoints; }

struct TwoFidelity {
  std::vector<double> truth = {0.4, 0.5, 0.45};
  std::vector<double> shift = {0.1, -0.05, 0.08};  // the cheap scale's parameter bias
  double cheap_gain = 1.25;                        // and its strength bias
  double target_sd = 0.02, cheap_sd = 0.06, chaos_sd = 0.002;
  uint64_t lab_seed = 7, path_seed = 11, replicate_seed = 13;
  std::vector<std::vector<double>> lab;  // per test, per point
  bool flat_target = false;              // the target does not respond at all
  int packings = 1;                      // an evaluation is the mean of this many
  Form form = Form::kPlain;

  void Record() {
    lab.assign(kTests, std::vector<double>(kPoints));
    for (int t = 0; t < kTests; ++t)
      for (int g = 0; g < kPoints; ++g)
        lab[t][g] = Curve(truth, t, X(g), form) + Packing(lab_seed, t, X(g), target_sd);
  }
  // Residuals relative to each recorded peak (as CompareCurves makes them).
  std::vector<double> Residuals(const std::vector<double>& u, bool cheap, uint64_t seed) const {
    std::vector<double> r;
    // Chaos: a hash of the point (the same point gives the same curve). A
    // bond strength above the plateau's edge never enters the computation
    // (no bond reaches it), so it does not enter the hash either: the DEM
    // gives bit-identical curves there.
    uint64_t h = seed;
    for (size_t j = 0; j < u.size(); ++j) {
      double v = u[j];
      if ((form == Form::kBonded || form == Form::kRidge) && j == 1)
        v = std::min(v + (cheap ? shift[1] : 0.0), 0.6);
      h = h * 31 + static_cast<uint64_t>(std::llround(v * 1e12));
    }
    std::mt19937_64 g(h);
    std::normal_distribution<double> chaos(0, chaos_sd);
    for (int t = 0; t < kTests; ++t)
      for (int k = 0; k < kPoints; ++k) {
        const double x = X(k);
        double y;
        if (cheap) {
          std::vector<double> v = u;
          for (int j = 0; j < 3; ++j) v[j] = v[j] + shift[j];
          y = cheap_gain * Curve(v, t, x, form, true) + Packing(seed, t, x, cheap_sd);
        } else {
          y = Curve(flat_target ? truth : u, t, x, form);
          for (int j = 0; j < packings; ++j)
            y += Packing(seed + 1000003u * j, t, x, target_sd) / packings;
        }
        y += chaos(g);
        r.push_back((y - lab[t][k]) / lab[t][kPoints - 1]);
      }
    return r;
  }
  ScaleBridgeProblem Problem(const std::vector<double>& start) const {
    ScaleBridgeProblem p;
    p.cheap = [this](const std::vector<std::vector<double>>& pts) {
      std::vector<PointEvaluation> out;
      for (const auto& u : pts) {
        PointEvaluation e;
        e.ok = true;
        e.residuals = Residuals(u, true, 5);
        out.push_back(e);
      }
      return out;
    };
    p.target = [this](const std::vector<TargetPoint>& pts) {
      std::vector<PointEvaluation> out;
      for (const auto& tp : pts) {
        PointEvaluation e;
        e.ok = true;
        e.residuals = Residuals(tp.unit, false, tp.replica == 0 ? path_seed : replicate_seed);
        out.push_back(e);
      }
      return out;
    };
    p.blocks.assign(kTests, kPoints);
    p.start_unit = start;
    return p;
  }
};

const std::vector<double> kStart = {0.28, 0.6, 0.35};  // where a cheap fit left it

// The two-valley models (Form::kBonded, Form::kRidge), recorded: the truth
// has weak bonds (0.3) and more friction (0.45); `rep` picks the packings.
TwoFidelity TwoValleys(Form form, uint64_t rep = 0) {
  TwoFidelity m;
  m.form = form;
  m.truth = {0.45, 0.3, 0.45};
  m.target_sd = 0.01;
  if (rep > 0) {
    m.lab_seed = 5000 + 3 * rep;
    m.path_seed = 5001 + 3 * rep;
    m.replicate_seed = 5002 + 3 * rep;
  }
  m.Record();
  return m;
}
// The fold's cheap calibration: where its fit ended (the strong-bond
// valley, first at the cheap scale), and its global search's samples (a
// 3 x 3 x 3 design with their cheap objectives).
const std::vector<double> kFoldStart = {0.14, 0.82, 0.22};
double CheapObjective(const TwoFidelity& m, const std::vector<double>& u) {
  double f = 0;
  for (double v : m.Residuals(u, true, 5)) f += v * v;
  return f;
}
ScaleBridgeProblem FoldProblem(const TwoFidelity& m, bool with_samples) {
  ScaleBridgeProblem p = m.Problem(kFoldStart);
  if (with_samples)
    for (double a : {0.2, 0.5, 0.8})
      for (double b : {0.2, 0.5, 0.8})
        for (double c : {0.2, 0.5, 0.8})
          p.cheap_samples.push_back({{a, b, c}, CheapObjective(m, {a, b, c})});
  return p;
}
bool Covers(const BridgeParameterInterval& iv, double truth) {
  return iv.low_unit <= truth && truth <= iv.high_unit;
}

// Where a cheap fit on the strong-bond plateau left each of them.
std::vector<double> PlateauStart(Form form) {
  return form == Form::kBonded ? std::vector<double>{0.04, 0.85, 0.42}
                               : std::vector<double>{0.02, 0.85, 0.37};
}

}  // namespace

TEST_CASE("scale bridge: finds the target scale's parameters in few target evaluations",
          "[bridge]") {
  TwoFidelity m;
  m.Record();
  ScaleBridgeOptions o;
  o.max_target_evaluations = 8;
  const ScaleBridgeSummary s = BridgeScales(m.Problem(kStart), o);
  REQUIRE(s.target_evaluations <= 8);
  REQUIRE(s.cheap_evaluations == 7);  // the start and 2 x 3 central differences
  CHECK(s.objective_best < 0.2 * s.objective_start);
  for (int j = 0; j < 3; ++j) {
    INFO("parameter " << j << ": " << s.best_unit[j] << " against " << m.truth[j]);
    CHECK(std::fabs(s.best_unit[j] - m.truth[j]) < std::fabs(kStart[j] - m.truth[j]));
    CHECK(s.intervals[j].low_unit <= s.best_unit[j]);
    CHECK(s.intervals[j].high_unit >= s.best_unit[j]);
  }
  // The start ran on two packings, and their difference is the noise.
  REQUIRE(s.iterations.size() >= 2);
  CHECK(s.iterations[1].note == "replicate packing");
  CHECK(s.noise_objective > 0);
  CHECK(s.objective_noise_sd > 0);
}

TEST_CASE("scale bridge: its 95% intervals cover the truth about 95% of the time", "[bridge]") {
  // 200 independent recordings, path and replicate packings: an interval
  // method that ignored the noise's correlation along a curve, the
  // recording's own packing, or the distance the bridge stopped short of
  // the optimum would cover far less often.
  int covered[3] = {0, 0, 0}, runs = 0;
  double width[3] = {0, 0, 0};
  for (uint64_t rep = 0; rep < 200; ++rep) {
    TwoFidelity m;
    m.lab_seed = 1000 + 3 * rep;
    m.path_seed = 1001 + 3 * rep;
    m.replicate_seed = 1002 + 3 * rep;
    m.Record();
    ScaleBridgeOptions o;
    o.max_target_evaluations = 8;
    const ScaleBridgeSummary s = BridgeScales(m.Problem(kStart), o);
    ++runs;
    for (int j = 0; j < 3; ++j) {
      const auto& iv = s.intervals[j];
      covered[j] += iv.low_unit <= m.truth[j] && m.truth[j] <= iv.high_unit;
      width[j] += (iv.high_unit - iv.low_unit) / 200;
    }
  }
  for (int j = 0; j < 3; ++j) {
    const double c = double(covered[j]) / runs;
    INFO("parameter " << j << ": coverage " << c << ", mean width " << width[j]);
    // 95% nominal; the binomial s.d. at n = 200 is 0.015. Measured: 0.98-1.0
    // (conservative: with four tests one of them carries most of a
    // parameter's weight, so the variance has 1.5-2 degrees of freedom).
    CHECK(c >= 0.88);
  }
  // The strength and the mobilisation strain are determined (the interval
  // is a fraction of the range); four pressures pin the exponent loosely.
  CHECK(width[0] < 0.5);
  CHECK(width[2] < 0.5);
}

TEST_CASE("scale bridge: a decrease inside the noise is not taken as progress", "[bridge]") {
  // The target does not respond to the parameters at all: whatever the
  // cheap Jacobian promises, every change of the objective is noise, so the
  // bridge must end where it started.
  TwoFidelity m;
  m.flat_target = true;
  m.chaos_sd = 0.01;
  m.Record();
  ScaleBridgeOptions o;
  o.max_target_evaluations = 10;
  const ScaleBridgeSummary s = BridgeScales(m.Problem(kStart), o);
  for (int j = 0; j < 3; ++j) CHECK(s.best_unit[j] == kStart[j]);
  for (const auto& it : s.iterations) CHECK((!it.accepted || it.note == "start"));
  // And it says the parameters are not determined.
  int undetermined = 0;
  for (const auto& iv : s.intervals) undetermined += !iv.determined;
  CHECK(undetermined >= 1);
}

TEST_CASE("scale bridge: a rejected step is not evaluated again", "[bridge]") {
  // The cheap model promises that a short step (0.07 in unit space, under
  // the trust radius) removes the target's residual, but the target does
  // not respond (its residual is the same plus packing noise anywhere), and
  // the change it sees is noise, so the Jacobian is not updated. Halving
  // the radius alone would give the same step again and spend an
  // evaluation on the same point (the known answer with the volume change
  // and two packings did, at its last evaluation): every trial point must
  // be new.
  const size_t tests = 3, points = 8, n = tests * points;
  Eigen::MatrixXd A(n, 3);
  for (size_t i = 0; i < n; ++i)
    for (int j = 0; j < 3; ++j) A(i, j) = std::sin(1.0 + 3.7 * i + 1.9 * j * j + j);
  const Eigen::Vector3d s0(0.05, -0.04, 0.03);
  const Eigen::VectorXd r0 = A * s0;
  const std::vector<double> u0 = {0.5, 0.5, 0.5};
  // A packing's noise (by its seed, the same at every point) and a chaos
  // a tenth of it (by the point).
  auto noise = [&](uint64_t seed, const std::vector<double>& u) {
    std::mt19937_64 g(seed);
    uint64_t h = seed;
    for (double v : u) h = h * 31 + static_cast<uint64_t>(std::llround(v * 1e12));
    std::mt19937_64 c(h);
    std::normal_distribution<double> e(0, 1e-2), chaos(0, 1e-3);
    Eigen::VectorXd out(n);
    for (size_t i = 0; i < n; ++i) out(i) = e(g) + chaos(c);
    return out;
  };
  ScaleBridgeProblem p;
  p.cheap = [&](const std::vector<std::vector<double>>& pts) {
    std::vector<PointEvaluation> out;
    for (const auto& u : pts) {
      Eigen::VectorXd r = r0;
      for (int j = 0; j < 3; ++j) r += A.col(j) * (u[j] - u0[j]);
      PointEvaluation e;
      e.ok = true;
      e.residuals.assign(r.data(), r.data() + n);
      out.push_back(e);
    }
    return out;
  };
  p.target = [&](const std::vector<TargetPoint>& pts) {
    std::vector<PointEvaluation> out;
    for (const auto& tp : pts) {
      const Eigen::VectorXd r = r0 + noise(tp.replica == 0 ? 11 : 13, tp.unit);
      PointEvaluation e;
      e.ok = true;
      e.residuals.assign(r.data(), r.data() + n);
      out.push_back(e);
    }
    return out;
  };
  p.blocks.assign(tests, points);
  p.start_unit = u0;
  ScaleBridgeOptions o;
  o.max_target_evaluations = 8;
  const ScaleBridgeSummary s = BridgeScales(p, o);
  int rejected = 0;
  for (size_t i = 0; i < s.iterations.size(); ++i) {
    const BridgeIteration& a = s.iterations[i];
    rejected += a.note == "worse" || a.note == "within the noise";
    if (a.note == "replicate packing") continue;  // the same point on another packing
    for (size_t j = 0; j < i; ++j) {
      const BridgeIteration& b = s.iterations[j];
      if (b.note == "replicate packing") continue;
      INFO("evaluations " << b.target_evaluation << " and " << a.target_evaluation);
      CHECK(a.unit != b.unit);
    }
  }
  CHECK(rejected >= 2);                                        // the case asked for
  for (int j = 0; j < 3; ++j) CHECK(s.best_unit[j] == u0[j]);  // nothing was progress
}

TEST_CASE("scale bridge: a valley the start's Jacobian cannot see is found by the probe",
          "[bridge]") {
  // The cheap fit ended on the plateau of strong bonds (bond strength 0.85:
  // no bond breaks, the friction-like strength compensating), the truth has
  // weak bonds (0.3) and more friction (0.45). At the start the bond's
  // column is zero, so a linearisation stays on the plateau with a misfit
  // far above the noise and an interval for the strength that misses the
  // truth (what the DEM's known answer showed); the probe finds the valley.
  const TwoFidelity m = TwoValleys(Form::kBonded);
  const std::vector<double> plateau = PlateauStart(Form::kBonded);
  ScaleBridgeOptions o;
  o.max_target_evaluations = 8;
  o.probe_points = 0;
  const ScaleBridgeSummary blind = BridgeScales(m.Problem(plateau), o);
  CHECK(blind.best_unit[1] > 0.6);
  CHECK(blind.objective_best > 2 * blind.noise_objective);
  CHECK_FALSE((blind.intervals[0].low_unit <= 0.45 && 0.45 <= blind.intervals[0].high_unit));

  o.probe_points = 5;
  const ScaleBridgeSummary s = BridgeScales(m.Problem(plateau), o);
  INFO("objective " << s.objective_start << " -> " << s.objective_best << " (blind "
                    << blind.objective_best << "), noise objective " << s.noise_objective
                    << ", target evaluations " << s.target_evaluations << ", cheap "
                    << s.cheap_evaluations);
  REQUIRE(s.probed == std::vector<size_t>{1});
  int jumps = 0;
  for (const auto& it : s.iterations) jumps += it.note == "other valley (probe)";
  CHECK(jumps == 1);
  CHECK(s.target_evaluations <= 8);
  CHECK(s.objective_best < 2 * s.noise_objective);
  for (int j = 0; j < 3; ++j) {
    const auto& iv = s.intervals[j];
    INFO("parameter " << j << ": " << s.best_unit[j] << " in [" << iv.low_unit << ", "
                      << iv.high_unit << "], truth " << m.truth[j]);
    CHECK(std::fabs(s.best_unit[j] - m.truth[j]) < 0.1);
    CHECK(iv.low_unit <= m.truth[j]);
    CHECK(m.truth[j] <= iv.high_unit);
  }
  // The plateau it left fits far worse than the noise: not an alternative.
  REQUIRE(s.alternatives.size() == 1);
  CHECK_FALSE(s.alternatives[0].within_noise);
}

TEST_CASE("scale bridge: two valleys the curves cannot tell apart are both inside the intervals",
          "[bridge]") {
  // On the ridge strong bonds with less friction fit exactly as well as the
  // truth's weak bonds with more: the bond strength is not determined, and
  // the strength's interval must be marginal over it (cover the truth's
  // 0.45), not conditional on the plateau's bond (0.33 there).
  const TwoFidelity m = TwoValleys(Form::kRidge);
  const std::vector<double> plateau = PlateauStart(Form::kRidge);
  ScaleBridgeOptions o;
  o.max_target_evaluations = 8;
  o.probe_points = 0;
  const ScaleBridgeSummary blind = BridgeScales(m.Problem(plateau), o);
  CHECK_FALSE((blind.intervals[0].low_unit <= 0.45 && 0.45 <= blind.intervals[0].high_unit));
  o.probe_points = 5;
  const ScaleBridgeSummary s = BridgeScales(m.Problem(plateau), o);
  INFO("objective " << s.objective_start << " -> " << s.objective_best << ", noise objective "
                    << s.noise_objective << ", target evaluations " << s.target_evaluations
                    << ", strength " << s.best_unit[0] << " in [" << s.intervals[0].low_unit << ", "
                    << s.intervals[0].high_unit << "]");
  REQUIRE(s.probed == std::vector<size_t>{1});
  REQUIRE_FALSE(s.alternatives.empty());
  CHECK(s.alternatives.back().within_noise);
  CHECK(s.intervals[0].covers_other_valley);
  CHECK(s.intervals[0].low_unit <= 0.45);
  CHECK(0.45 <= s.intervals[0].high_unit);
  CHECK_FALSE(s.intervals[1].determined);
  CHECK(s.target_evaluations <= 8);
}

TEST_CASE(
    "scale bridge: with two valleys the intervals still cover the truth about 95% of the time",
    "[bridge]") {
  // The plateau and the ridge over 100 recordings each: the probe's jump
  // and its widening must leave intervals that are right, not only wide
  // (the bond strength spans its range on the ridge, as it must).
  for (Form form : {Form::kBonded, Form::kRidge}) {
    int covered[3] = {0, 0, 0};
    double width[3] = {0, 0, 0};
    const int n = 100;
    for (int rep = 0; rep < n; ++rep) {
      const TwoFidelity m = TwoValleys(form, static_cast<uint64_t>(rep) + 1);
      ScaleBridgeOptions o;
      o.max_target_evaluations = 8;
      const ScaleBridgeSummary s = BridgeScales(m.Problem(PlateauStart(form)), o);
      for (int j = 0; j < 3; ++j) {
        const auto& iv = s.intervals[j];
        covered[j] += iv.low_unit <= m.truth[j] && m.truth[j] <= iv.high_unit;
        width[j] += (iv.high_unit - iv.low_unit) / n;
      }
    }
    for (int j = 0; j < 3; ++j) {
      INFO((form == Form::kBonded ? "plateau" : "ridge")
           << ", parameter " << j << ": coverage " << double(covered[j]) / n << ", mean width "
           << width[j]);
      // Measured: plateau 0.95 / 0.98 / 0.99, ridge 1.0 / 1.0 / 0.99 (the
      // ridge's strength 0.71 before a probed valley was compared at its
      // refitted bottom, not at the probe point).
      CHECK(covered[j] >= 88);
    }
  }
}

TEST_CASE("scale bridge: a valley the cheap scale ranks second is found among its samples",
          "[bridge]") {
  // The fold (the DEM's known answer in small, studies/bridge_known_answer.md):
  // the cheap scale fits its strong-bond valley better than the truth's
  // weak bonds, the target scale the other way round; in the strong-bond
  // valley the mobilisation parameter is pressed to its bound. Bridged
  // from there alone, the bridge stays in that valley and its intervals
  // miss the truth (what the DEM showed: an overconfident interval);
  // given the cheap calibration's samples, it descends the other valley
  // at the cheap scale, lets the target scale rank the two, and ends in
  // the truth's valley with the truth inside every interval.
  const TwoFidelity m = TwoValleys(Form::kFold);
  double cheap_weak = 1e300;  // the cheap scale's best among weak bonds
  for (int a = 0; a <= 20; ++a)
    for (int b = 0; b <= 11; ++b)
      for (int c = 0; c <= 20; ++c)
        cheap_weak = std::min(cheap_weak, CheapObjective(m, {a / 20.0, b / 20.0, c / 20.0}));
  REQUIRE(CheapObjective(m, kFoldStart) < 0.5 * cheap_weak);
  ScaleBridgeOptions o;
  o.max_target_evaluations = 8;
  const ScaleBridgeSummary blind = BridgeScales(FoldProblem(m, false), o);
  CHECK(blind.best_unit[1] > 0.6);
  CHECK(blind.best_unit[2] < 0.02);
  CHECK(blind.cheap_valleys.empty());
  CHECK_FALSE(Covers(blind.intervals[1], m.truth[1]));
  CHECK_FALSE(Covers(blind.intervals[2], m.truth[2]));
  CHECK(blind.floor_excess_sd > 2);  // and it says the fit is above the noise floor

  const ScaleBridgeSummary s = BridgeScales(FoldProblem(m, true), o);
  INFO("objective " << s.objective_start << " -> " << s.objective_best << " (blind "
                    << blind.objective_best << "), noise objective " << s.noise_objective
                    << ", target evaluations " << s.target_evaluations << ", cheap "
                    << s.cheap_evaluations << ", " << s.message);
  REQUIRE(s.cheap_valleys.size() >= 1);
  int ranked = 0;
  for (const auto& it : s.iterations) ranked += it.note == "other cheap valley";
  CHECK(ranked >= 1);
  CHECK(s.chosen_valley >= 0);
  CHECK(s.target_evaluations <= 8);
  CHECK(s.objective_best < 2 * s.noise_objective);
  CHECK(s.floor_excess_sd < 2);
  for (int j = 0; j < 3; ++j) {
    INFO("parameter " << j << ": " << s.best_unit[j] << " in [" << s.intervals[j].low_unit << ", "
                      << s.intervals[j].high_unit << "], truth " << m.truth[j]);
    CHECK(std::fabs(s.best_unit[j] - m.truth[j]) < 0.1);
    CHECK(Covers(s.intervals[j], m.truth[j]));
  }
  // The strong-bond valley it left fits worse than the noise allows.
  REQUIRE_FALSE(s.alternatives.empty());
  for (const auto& a : s.alternatives)
    if (a.unit[1] > 0.6) CHECK_FALSE(a.within_noise);
}

TEST_CASE(
    "scale bridge: with the cheap valleys ranked the intervals cover the truth about 95% of "
    "the time",
    "[bridge]") {
  // The fold over 100 recordings: bridged from the cheap optimum alone the
  // intervals of the bond and the mobilisation miss the truth most of the
  // time (measured 36% and 24% coverage); with the cheap samples ranked at
  // the target scale they are right (measured 95 / 94 / 94%, all 100 runs
  // in the truth's valley, 6.6 target evaluations on average).
  const int n = 100;
  int covered[2][3] = {{0, 0, 0}, {0, 0, 0}}, in_truth_valley = 0;
  for (int rep = 1; rep <= n; ++rep) {
    const TwoFidelity m = TwoValleys(Form::kFold, static_cast<uint64_t>(rep));
    for (int with = 0; with < 2; ++with) {
      ScaleBridgeOptions o;
      o.max_target_evaluations = 8;
      const ScaleBridgeSummary s = BridgeScales(FoldProblem(m, with == 1), o);
      for (int j = 0; j < 3; ++j) covered[with][j] += Covers(s.intervals[j], m.truth[j]);
      if (with == 1) in_truth_valley += s.best_unit[1] < 0.575;
    }
  }
  for (int j = 0; j < 3; ++j) {
    INFO("parameter " << j << ": coverage " << covered[1][j] << "% (blind " << covered[0][j]
                      << "%)");
    CHECK(covered[1][j] >= 88);
  }
  CHECK(covered[0][2] < 60);  // the failure the samples repair
  CHECK(in_truth_valley >= 90);
}

TEST_CASE("scale bridge: bad options and mismatched models are errors that say what to do",
          "[bridge]") {
  ScaleBridgeOptions o;
  std::string err;
  REQUIRE(o.IsValid(&err));
  o.max_target_evaluations = 1;
  CHECK_FALSE(o.IsValid(&err));
  CHECK_THAT(err, Contains("at least 2"));
  o = {};
  o.min_radius = 1;
  CHECK_FALSE(o.IsValid(&err));
  o = {};
  o.probe_points = -1;
  CHECK_FALSE(o.IsValid(&err));
  CHECK_THAT(err, Contains("probe_points"));
  o = {};
  o.valleys = 0;
  CHECK_FALSE(o.IsValid(&err));
  CHECK_THAT(err, Contains("valleys"));
  TwoFidelity m;
  m.Record();
  ScaleBridgeProblem p = m.Problem(kStart);
  p.cheap_samples = {{{0.9, 0.9}, 1.0}};  // two coordinates of three
  CHECK_THROWS_WITH(BridgeScales(p, {}), Contains("cheap sample has 2 coordinates"));
  p = m.Problem(kStart);
  p.blocks = {kPoints};  // covers one test of four
  CHECK_THROWS_WITH(BridgeScales(p, {}), Contains("blocks cover"));
  p = m.Problem(kStart);
  p.target = [](const std::vector<TargetPoint>& pts) {
    std::vector<PointEvaluation> out(pts.size());
    for (auto& e : out) e.error = "rank 3 died";
    return out;
  };
  CHECK_THROWS_WITH(BridgeScales(p, {}), Contains("rank 3 died"));
}

// ---- On the DEM: cheap scale 4 (~400 particles) to target scale 3 (~1,000).

namespace {
const char* kBridgeConfig = R"([calibration]
scale = 4
target_scale = 3
strain = 0.05
packing_seeds = [1]
robustness_seeds = []
stages = ["clay", "bridge"]
[stages.clay]
free = ["clay.friction", "clay.effective_modulus"]
global = "none"
local = "ceres"
ceres_iterations = 3
derivative_step = 0.05
[stages.bridge]
free = ["clay.friction", "clay.effective_modulus"]
max_target_evaluations = 4
)";
}  // namespace

TEST_CASE("scale bridge on the DEM: scale 4 to 3, truth inside the intervals, resumable",
          "[bridge][calibration][slow]") {
  namespace fs = std::filesystem;
  using demcal::testing::Fresh;
  using demcal::testing::Shell;
  using demcal::testing::Slurp;
  const fs::path dir = Fresh("scale_bridge");
  // Recordings at the target scale on a packing the calibration does not
  // use, with parameters it does not start from.
  ModelParameters truth;
  truth.clay.friction = 0.45;
  truth.clay.effective_modulus = 20e6;
  SyntheticLabOptions so;
  so.sigma3_kpa = {50, 200};
  so.layers = {0};
  so.seeds = {101};
  so.scale = 3;
  so.strain = 0.05;
  so.tensile = false;
  so.quiet = true;
  std::ofstream(dir / "lab.csv") << MakeSyntheticLab(truth, so).csv;
  std::ofstream(dir / "cal.toml") << kBridgeConfig;
  const std::string cal = std::string(DEMCAL_BINARY) + " calibrate --quiet --no-plots --lab " +
                          (dir / "lab.csv").string() + " --config " + (dir / "cal.toml").string() +
                          " --out " + (dir / "out").string();
  REQUIRE(Shell(cal + " > /dev/null") == 0);
  const auto j = nlohmann::json::parse(Slurp(dir / "out" / "summary.json"));
  CHECK(j["target_scale"].get<double>() == 3);
  const size_t target_runs = j["target_dem_runs"];
  CHECK(target_runs >= 4);      // the start on two packings, two tests
  CHECK(target_runs <= 4 * 2);  // the budget: four evaluations of two tests
  REQUIRE(j["rmse_relative"].size() == 2);
  REQUIRE(j["rmse_relative_cheap_scale"].size() == 2);
  // Its cost per stage, from the runs' times: more ranks never take longer,
  // and the stages that made runs took run time.
  for (const auto& st : j["stages"]) {
    const auto& est = st["estimated_wall_s_on_ranks"];
    REQUIRE(est.size() == 3);
    CHECK(est["12"].get<double>() >= est["48"].get<double>());
    CHECK(est["48"].get<double>() >= est["192"].get<double>());
    CHECK(st["estimated_wall_s_here"].get<double>() >= est["12"].get<double>());
    CHECK(st["run_time_s"].get<double>() > 0);
  }
  const auto& b = j["bridge"];
  CHECK(b["objective"].get<double>() <=
        b["objective_start"].get<double>() + 2 * b["objective_noise_sd"].get<double>());
  const double truth_values[2] = {0.45, 20e6};
  REQUIRE(b["parameters"].size() == 2);
  for (size_t i = 0; i < 2; ++i) {
    const auto& p = b["parameters"][i];
    const double lo = p["interval"][0], hi = p["interval"][1], v = p["value"];
    INFO(p["name"].get<std::string>()
         << " = " << v << " in [" << lo << ", " << hi << "], truth " << truth_values[i]);
    CHECK(lo <= v);
    CHECK(v <= hi);
    CHECK(lo <= truth_values[i]);
    CHECK(truth_values[i] <= hi);
  }
  // Resumed: every run served by the journal, the same result (with the
  // report and its figures this time).
  const std::string before = Slurp(dir / "out" / "calibrated.toml");
  std::string with_report = cal;
  with_report.erase(with_report.find(" --no-plots"), std::string(" --no-plots").size());
  REQUIRE(Shell(with_report + " --resume > /dev/null") == 0);
  // The report's next steps are at the target scale, on this file.
  const std::string params = (dir / "out" / "calibrated.toml").string();
  CHECK_THAT(
      Slurp(dir / "out" / "report.md"),
      Contains("demcal micro --params " + params + " --scale 3\n") &&
          Contains("demcal diagnose --params " + params + " --scale 3 --fingerprint-scale 4\n"));
  const auto r = nlohmann::json::parse(Slurp(dir / "out" / "summary.json"));
  CHECK(r["dem_runs"].get<size_t>() == 0);
  CHECK(Slurp(dir / "out" / "calibrated.toml") == before);
  // Its cost is still the runs' own: none made now, the same run time.
  CHECK(r["bridge"]["target_runs_made"].get<size_t>() == 0);
  CHECK(b["target_run_time_s"].get<double>() > 0);
  CHECK(r["bridge"]["target_run_time_s"].get<double>() == b["target_run_time_s"].get<double>());
  CHECK(r["bridge"]["cheap_run_time_s"].get<double>() == b["cheap_run_time_s"].get<double>());
  // A larger budget is not another configuration: resumed with it, the
  // bridge goes on from the same path (every earlier run served) where it
  // had stopped for its budget, and stops where it stopped otherwise.
  REQUIRE(Shell(cal + " --resume --target-evaluations 6 > /dev/null") == 0);
  const auto more = nlohmann::json::parse(Slurp(dir / "out" / "summary.json"));
  const size_t target_before = j["target_dem_runs"], target_after = more["target_dem_runs"];
  CHECK(more["bridge"]["target_runs_made"].get<size_t>() == target_after - target_before);
  CHECK(target_after <= 6 * 2);
  if (b["stop"].get<std::string>().rfind("target-scale budget spent", 0) == 0)
    CHECK(target_after > target_before);
  else
    CHECK(target_after == target_before);
  CHECK(more["bridge"]["objective"].get<double>() <= b["objective"].get<double>());
  // Resuming that journal with another target scale is refused: its
  // configuration is another one.
  const int rc =
      Shell(cal + " --target-scale 2 --resume > " + (dir / "err.txt").string() + " 2>&1");
  CHECK(WEXITSTATUS(rc) == 2);
  CHECK_THAT(Slurp(dir / "err.txt"), Contains("different calibration configuration"));
}

TEST_CASE("a bridge to a scale no finer than the calibration's is refused", "[bridge][inputs]") {
  CalibrationConfig c = DefaultCalibrationConfig();
  c.stages = {"clay", "bridge"};
  c.target_scale = 3;  // = scale
  std::string err;
  CHECK_FALSE(c.IsValid(&err));
  CHECK_THAT(err, Contains("not finer than the calibration's scale 3"));
  c.target_scale = 1;
  CHECK(c.IsValid(&err));
  c.target_replicate_seed = c.packing_seeds[0];
  CHECK_FALSE(c.IsValid(&err));
  CHECK_THAT(err, Contains("target_replicate_seed"));
  // The bridge's keys belong to a bridge stage.
  CHECK_THROWS_WITH(ParseCalibrationToml("[stages.clay]\nmax_target_evaluations = 3\n", "c.toml"),
                    Contains("bridge stage"));
  CHECK_THROWS_WITH(ParseCalibrationToml("[stages.clay]\nprobe_points = 3\n", "c.toml"),
                    Contains("bridge stage"));
  // The valley probe's setting: read, checked, and part of the journal's
  // configuration only when not the default (older journals stay valid).
  const CalibrationConfig off = ParseCalibrationToml(
      "[calibration]\nstages = [\"clay\", \"bridge\"]\n[stages.bridge]\nprobe_points = 0\n",
      "c.toml");
  CHECK(off.stage.at("bridge").bridge.probe_points == 0);
  CalibrationConfig dflt = off;
  dflt.stage.at("bridge").bridge.probe_points = ScaleBridgeOptions{}.probe_points;
  CHECK(off.Describe() != dflt.Describe());
  CHECK(dflt.Describe().find("probe=") == std::string::npos);
  CHECK_THROWS_WITH(
      ParseCalibrationToml(
          "[calibration]\nstages = [\"clay\", \"bridge\"]\n[stages.bridge]\nprobe_points = -1\n",
          "c.toml"),
      Contains("probe_points"));
  // The cheap valleys' settings: the same.
  const CalibrationConfig one = ParseCalibrationToml(
      "[calibration]\nstages = [\"clay\", \"bridge\"]\n[stages.bridge]\nvalleys = 1\n"
      "valley_separation = 0.2\n",
      "c.toml");
  CHECK(one.stage.at("bridge").bridge.valleys == 1);
  CHECK(one.stage.at("bridge").bridge.valley_separation == 0.2);
  CHECK(one.Describe().find("valleys=1,0.2") != std::string::npos);
  CHECK(dflt.Describe().find("valleys=") == std::string::npos);
  CHECK_THROWS_WITH(ParseCalibrationToml("[stages.clay]\nvalleys = 2\n", "c.toml"),
                    Contains("bridge stage"));
  // Target evaluations as means of k packings: read, in the journal's
  // configuration only when set, and checked.
  const char* two =
      "[calibration]\nstages = [\"clay\", \"bridge\"]\ntarget_packing_seeds = [1, 3]\n"
      "target_replicate_seeds = [2, 4]\n";
  const CalibrationConfig k2 = ParseCalibrationToml(two, "c.toml");
  CHECK(k2.TargetPathSeeds() == std::vector<uint64_t>{1, 3});
  CHECK(k2.TargetReplicateSeeds() == std::vector<uint64_t>{2, 4});
  CHECK(k2.IsValid(&err));
  CHECK(k2.Describe().find("target_packings=1;3;/2;4;") != std::string::npos);
  CHECK(dflt.Describe().find("target_packings") == std::string::npos);
  CHECK(dflt.TargetPathSeeds() == std::vector<uint64_t>{dflt.packing_seeds[0]});
  CalibrationConfig bad = k2;
  bad.target_replicate_seeds = {2};
  CHECK_FALSE(bad.IsValid(&err));
  CHECK_THAT(err, Contains("the same number of seeds"));
  bad.target_replicate_seeds = {3, 4};
  CHECK_FALSE(bad.IsValid(&err));
  CHECK_THAT(err, Contains("seed 3 is in both"));
  CHECK_THROWS_WITH(ParseCalibrationToml("[calibration]\ntarget_packing_seeds = [1.5]\n", "c.toml"),
                    Contains("whole, non-negative seeds"));
  CHECK_THROWS_WITH(
      ParseCalibrationToml(
          "[calibration]\nstages = [\"clay\", \"bridge\"]\n[stages.bridge]\nvalleys = 0\n",
          "c.toml"),
      Contains("valleys must be >= 1"));
}

TEST_CASE("the bridge's other valleys are seeded from the last clay stage's evaluated points",
          "[bridge]") {
  const CalibrationConfig c = DefaultCalibrationConfig();
  ParameterSpace space = c.space;
  space.SetFree({"clay.friction", "clay.effective_modulus"});
  auto row = [&](const std::string& stage, double friction, double modulus, bool ok, double f) {
    HistoryRow h;
    h.stage = stage;
    h.ok = ok;
    h.objective = f;
    for (const auto& p : c.space.parameters())
      h.values.push_back(p.name == "clay.friction"            ? friction
                         : p.name == "clay.effective_modulus" ? modulus
                                                              : p.value);
    return h;
  };
  const std::vector<HistoryRow> history = {
      row("geogrid", 0.3, 5e6, true, 0.1),  // another kind of stage: not a seed
      row("clay", 0.6, 2e7, true, 1.5),
      row("clay", 1.2, 8e7, false, 0.0),  // failed: not a seed
      row("clay", 0.9, 5e7, true, 0.7),
      row("interface", 0.4, 3e7, true, 0.2),  // its objective is over other tests
  };
  const auto clay = CheapSamples(c, {"geogrid", "clay", "cohesion", "interface"}, history, space);
  REQUIRE(clay.size() == 2);
  CHECK(clay[0].objective == 1.5);
  CHECK(clay[1].objective == 0.7);
  CHECK(clay[1].unit == space.ToUnit({0.9, 5e7}));
  CHECK(CheapSamples(c, {"geogrid"}, history, space).empty());  // no clay stage ran
}

TEST_CASE("scale bridge: a parameter the curves do not respond to is not determined", "[bridge]") {
  // Three parameters, the third with no effect at all (a zero Jacobian
  // column, as a bond strength that no bond reaches): its interval must
  // span its range, not collapse onto the estimate.
  const size_t m = 8;
  std::vector<double> J(m * 3), r(m), d(m);
  for (size_t i = 0; i < m; ++i) {
    J[i * 3 + 0] = 1.0 + 0.1 * i;
    J[i * 3 + 1] = 0.5 - 0.05 * i;
    J[i * 3 + 2] = 0.0;
    r[i] = 0.01 * ((i % 3) - 1.0);
    d[i] = 0.02 * ((i % 2) ? 1 : -1);
  }
  const auto iv = BridgeIntervals({0.5, 0.5, 0.5}, J, r, d, {4, 4}, ScaleBridgeOptions{});
  REQUIRE(iv.size() == 3);
  CHECK(iv[0].determined);
  CHECK_FALSE(iv[2].determined);
  CHECK(iv[2].low_unit == 0);
  CHECK(iv[2].high_unit == 1);
}

TEST_CASE("scale bridge: with each evaluation the mean of k packings the noise floor is right",
          "[bridge]") {
  // The replicate difference of two k-packing means carries 2/k of one
  // packing's variance, the residual at the truth (the mean against one
  // recorded packing) 1/k + 1: the noise objective must be the latter's
  // expectation, which needs the factor sqrt((k + 1) / 2). Measured over 400
  // recordings, both as the mean |r|^2 at the truth over the mean noise
  // objective (1 when right; (k + 1) / 2 = 2 without the factor at k = 3).
  for (int k : {1, 3}) {
    double at_truth = 0, floor_with = 0, floor_without = 0;
    for (uint64_t rep = 0; rep < 400; ++rep) {
      TwoFidelity m;
      m.packings = k;
      m.lab_seed = 3000 + 3 * rep;
      m.path_seed = 3001 + 3 * rep;
      m.replicate_seed = 3002 + 3 * rep;
      m.Record();
      for (double v : m.Residuals(m.truth, false, m.path_seed)) at_truth += v * v;
      ScaleBridgeOptions o;
      o.max_target_evaluations = 2;  // the start on both packing sets only
      ScaleBridgeProblem p = m.Problem(m.truth);
      floor_without += BridgeScales(p, o).noise_objective;
      p.noise_scale = std::sqrt((k + 1) / 2.0);
      floor_with += BridgeScales(p, o).noise_objective;
    }
    INFO("k " << k << ": mean |r|^2 at the truth " << at_truth / 400 << ", noise objective "
              << floor_with / 400 << " (without the factor " << floor_without / 400 << ")");
    CHECK(at_truth / floor_with == Approx(1.0).margin(0.1));
    if (k == 3) CHECK(at_truth / floor_without > 1.7);
  }
}
