// The diagnosis's statistics against known answers (linear models with
// known noise), and the diagnosis pipeline on a small concealed effect.
#include <algorithm>
#include <catch2/catch.hpp>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <random>

#include "calibrate/calibration/calibration_config.h"
#include "calibrate/diagnosis/boundary_fingerprint.h"
#include "calibrate/diagnosis/next_test.h"
#include "calibrate/omitted_effect_score.h"
#include "kernel/effects/membrane_restraint.h"
#include "objectives/lab_data.h"
#include "objectives/lab_import.h"
#include "runs/executor/dem_runner.h"
#include "runs/files/calibration_file.h"
#include "runs/files/params_file.h"
#include "runs/jobs/calibration_job.h"
#include "runs/jobs/diagnosis_job.h"
#include "runs/jobs/diagnosis_selftest.h"
#include "runs/jobs/synthetic_lab.h"
#include "test_files.h"

using namespace demcal;
using Catch::Matchers::Contains;
using demcal::testing::Fresh;
using demcal::testing::Shell;
using demcal::testing::Slurp;
namespace fs = std::filesystem;

namespace {
// n residual points, two free columns, smooth noise as packing noise looks
// (a random offset and a random wave per realisation); the recordings add
// white scatter of known variance on top.
struct LinearCase {
  Eigen::MatrixXd Jp;
  Eigen::VectorXd je, je_other;
  std::mt19937_64 rng{7};
  std::normal_distribution<double> g{0, 1};
  int n = 60;
  LinearCase() {
    Jp.resize(n, 2);
    je.resize(n);
    je_other.resize(n);
    for (int i = 0; i < n; ++i) {
      const double x = i / (n - 1.0);
      Jp(i, 0) = 1.0;     // a modulus: uniform shift
      Jp(i, 1) = x;       // a friction: grows with strain
      je[i] = x * x * x;  // the effect: late, curved
      je_other[i] = std::sin(6.0 * x);
    }
  }
  Eigen::VectorXd Noise() {
    const double a = g(rng), b = g(rng);
    Eigen::VectorXd d(n);
    for (int i = 0; i < n; ++i) d[i] = 0.2 * a + 0.2 * b * std::cos(3.0 * i / (n - 1.0));
    return d;
  }
  Eigen::VectorXd White() {
    Eigen::VectorXd d(n);
    for (int i = 0; i < n; ++i) d[i] = 0.02 * g(rng);
    return d;
  }
};

// The recordings of the pipeline tests: two plain tests (50 and 200 kPa) at
// scale 4 to 10% strain on packing 101, 1 kPa noise, no tensile target.
SyntheticLabOptions SmallPlainLab(const std::string& cache_dir) {
  SyntheticLabOptions so;
  so.sigma3_kpa = {50, 200};
  so.layers = {0};
  so.seeds = {101};
  so.scale = 4;
  so.strain = 0.10;
  so.noise_kpa = 1.0;
  so.tensile = false;
  so.quiet = true;
  so.cache_dir = cache_dir;
  return so;
}

// The small diagnosis of those recordings: friction free, three candidates,
// one model step.
DiagnosisJobOptions SmallFrictionDiagnosis(const fs::path& dir) {
  DiagnosisJobOptions d;
  d.scale = 4;
  d.strain = 0.10;
  d.noise_seeds = {2, 3, 4};
  d.free = {"clay.friction"};
  d.effects = {"membrane_restraint", "platen_friction", "undrained_pore_pressure"};
  d.max_effects = 1;
  // What the recordings cannot see (menu runs per unseen candidate) is
  // checked on the closed-form model (tests/test_next_test.cpp).
  d.reveal_candidates = 0;
  d.quiet = true;
  d.cache_dir = (dir / "cache").string();
  d.out_dir = (dir / "diagnose").string();
  return d;
}
// The model-step tests' case: those recordings (no effect in them), a
// friction 50% too high at the start (truth 0.3), every candidate let
// through (alpha 0.49, the largest allowed; no chaos screen: these tests are
// about the refit, not the screen), two LM iterations per refit.
struct WrongFrictionCase {
  fs::path dir;
  DiagnosisJobOptions d;
  LabData lab;
  ModelParameters start;
  explicit WrongFrictionCase(const fs::path& folder)
      : dir(folder), d(SmallFrictionDiagnosis(folder)) {
    d.alpha = 0.49;
    d.min_signal_to_chaos = 0;
    d.ceres_iterations = 2;
    // These tests check the refits' bookkeeping; the profile's interval is
    // checked on the concealed pore pressure (and saves 7+ runs a step here).
    d.profile_points = 0;
    // The next-test advice (~35 runs when the step's two explanations are
    // not separated) is checked in the refit_candidates test only.
    d.next_tests.clear();
    lab = ParseLabCsv(MakeSyntheticLab(ModelParameters{}, SmallPlainLab(d.cache_dir)).csv,
                      "synthetic");
    start.clay.friction = 0.45;
  }
};
}  // namespace

TEST_CASE("omitted-effect score test: a concealed effect is found and its strength recovered",
          "[diagnosis]") {
  LinearCase c;
  const double theta = 2.0;
  // sim - data: the data carry the effect, the model does not; the free
  // parameters are slightly off.
  Eigen::VectorXd r = -theta * c.je + 0.3 * c.Jp.col(0) - 0.2 * c.Jp.col(1) + c.Noise() + c.White();
  std::vector<Eigen::VectorXd> noise;
  for (int k = 0; k < 8; ++k) noise.push_back(c.Noise());
  const Eigen::VectorXd white = Eigen::VectorXd::Constant(c.n, 0.02 * 0.02);
  const OmittedEffectScore t = ScoreOmittedEffect(r, c.Jp, c.je, noise, white);
  CHECK(t.identifiable);
  CHECK(t.p_value < 1e-3);
  CHECK(t.strength == Approx(theta).margin(3 * t.strength_se));
  CHECK(t.strength_se < 0.5);
  CHECK(t.explained_fraction > 0.2);
  // A different shape explains less.
  const OmittedEffectScore o = ScoreOmittedEffect(r, c.Jp, c.je_other, noise, white);
  CHECK(o.statistic < t.statistic);
}

TEST_CASE("marginal standard error: the least-squares formula, growing along a valley",
          "[diagnosis]") {
  LinearCase c;
  Eigen::MatrixXd J(c.n, 3);
  J << c.Jp, c.je;
  // White noise of known variance only: exactly sigma sqrt([(J'J)^-1]_kk).
  const double sigma = 0.02;
  const Eigen::VectorXd white = Eigen::VectorXd::Constant(c.n, sigma * sigma);
  const Eigen::MatrixXd inv = (J.transpose() * J).inverse();
  const std::vector<Eigen::VectorXd> none = {Eigen::VectorXd::Zero(c.n)};
  for (Eigen::Index k = 0; k < 3; ++k)
    CHECK(MarginalStandardError(J, k, none, white) ==
          Approx(sigma * std::sqrt(inv(k, k))).epsilon(1e-9));
  // Marginal, not conditional: larger than with the others held fixed.
  CHECK(MarginalStandardError(J, 2, none, white) > sigma / J.col(2).norm() * 1.5);
  // A column the others nearly reproduce (a valley): the error grows as
  // 1 / sin of its angle to their span, and is infinite on it.
  Eigen::MatrixXd V = J;
  V.col(2) = c.Jp.col(1) + 1e-3 * c.je;
  const double se_valley = MarginalStandardError(V, 2, none, white);
  CHECK(se_valley > 100 * MarginalStandardError(J, 2, none, white));
  V.col(2) = 2.0 * c.Jp.col(1);
  CHECK(std::isinf(MarginalStandardError(V, 2, none, white)));
  // With curve-wide noise measured from realisations: the estimate's scatter
  // over repeated fits matches the error (8 realisations per fit).
  const int reps = 1500;
  double sum = 0, sum2 = 0, se_mean = 0;
  const Eigen::VectorXd truth = (Eigen::VectorXd(3) << 0.5, -1.0, 2.0).finished();
  const Eigen::ColPivHouseholderQR<Eigen::MatrixXd> qr(J);
  for (int k = 0; k < reps; ++k) {
    const Eigen::VectorXd y = J * truth + c.Noise() + c.White();
    const double x2 = qr.solve(y)[2];
    sum += x2;
    sum2 += x2 * x2;
    std::vector<Eigen::VectorXd> noise;
    for (int s = 0; s < 8; ++s) noise.push_back(c.Noise());
    se_mean += MarginalStandardError(J, 2, noise, white) / reps;
  }
  const double mean = sum / reps, sd = std::sqrt(sum2 / reps - mean * mean);
  CHECK(mean == Approx(2.0).margin(3 * sd / std::sqrt(reps)));
  CHECK(se_mean == Approx(sd).epsilon(0.1));
  CHECK_THROWS_AS(MarginalStandardError(J, 3, none, white), std::invalid_argument);
  CHECK_THROWS_AS(MarginalStandardError(J, 0, {}, Eigen::VectorXd()), std::invalid_argument);
}

TEST_CASE("omitted-effect score test: under the null the rejection rate is alpha", "[diagnosis]") {
  LinearCase c;
  const Eigen::VectorXd white = Eigen::VectorXd::Constant(c.n, 0.02 * 0.02);
  int rejected = 0;
  const int reps = 2000;
  for (int k = 0; k < reps; ++k) {
    Eigen::VectorXd r = 0.5 * c.Jp.col(1) + c.Noise() + c.White();
    std::vector<Eigen::VectorXd> noise;
    for (int s = 0; s < 4; ++s) noise.push_back(c.Noise());
    if (ScoreOmittedEffect(r, c.Jp, c.je, noise, white).p_value < 0.05) ++rejected;
  }
  // F(1, 4) with the smooth variance estimated along the fingerprint and the
  // white part known: close to the nominal 5% (slightly below, as part of
  // the variance is known exactly rather than estimated).
  const double rate = rejected / static_cast<double>(reps);
  CHECK(rate > 0.02);
  CHECK(rate < 0.07);
}

TEST_CASE(
    "omitted-effect score test: at its detection limit an effect is detected with the limit's "
    "power",
    "[diagnosis]") {
  // The limit from the null's scores (its mean over draws: each draw's
  // variance is estimated from four realisations), then 2000 recordings
  // with the effect at that strength: the share the test flags at alpha
  // must be the power the limit was computed for.
  LinearCase c;
  const Eigen::VectorXd white = Eigen::VectorXd::Constant(c.n, 0.02 * 0.02);
  auto draw = [&](double theta) {
    Eigen::VectorXd r = -theta * c.je + 0.5 * c.Jp.col(1) + c.Noise() + c.White();
    std::vector<Eigen::VectorXd> noise;
    for (int s = 0; s < 4; ++s) noise.push_back(c.Noise());
    return ScoreOmittedEffect(r, c.Jp, c.je, noise, white);
  };
  const double alpha = 0.05, power = 0.8;
  double limit = 0;
  for (int k = 0; k < 400; ++k) limit += DetectionLimit(draw(0), alpha, power) / 400;
  int detected = 0;
  const int reps = 2000;
  for (int k = 0; k < reps; ++k) detected += draw(limit).p_value < alpha;
  const double rate = detected / static_cast<double>(reps);
  INFO("limit " << limit << " (fingerprint steps), detected " << rate);
  CHECK(rate > power - 0.06);
  CHECK(rate < power + 0.06);
  // Half the limit is detected far less often, and a reproduced fingerprint
  // has none.
  int half = 0;
  for (int k = 0; k < 500; ++k) half += draw(limit / 2).p_value < alpha;
  CHECK(half / 500.0 < 0.5);
  OmittedEffectScore unseen;
  unseen.identifiable = false;
  CHECK(std::isinf(DetectionLimit(unseen, alpha, power)));
  CHECK_THROWS_WITH(DetectionLimit(unseen, 0, power), Contains("alpha"));
}

TEST_CASE(
    "held-out score test: the prediction error of a fit to the other rows, alpha under the null",
    "[diagnosis]") {
  // Rows 0-39 fitted, 40-59 held out (the curves' late part, as a held-out
  // sigma3 is an extrapolation).
  LinearCase c;
  std::vector<bool> held(c.n, false);
  for (int i = 40; i < c.n; ++i) held[i] = true;
  // P r is the held rows' residual after the free parameters' least-squares
  // fit to the fitted rows alone.
  const Eigen::VectorXd r = -1.5 * c.je + 0.4 * c.Jp.col(0) + c.Noise() + c.White();
  const Eigen::MatrixXd P = HeldOutPrediction(c.Jp, held);
  const Eigen::VectorXd beta = c.Jp.topRows(40).colPivHouseholderQr().solve(r.head(40));
  const Eigen::VectorXd expected = r.tail(20) - c.Jp.bottomRows(20) * beta;
  CHECK((P * r - expected).norm() < 1e-10 * expected.norm());
  CHECK((P * c.Jp).norm() < 1e-10);  // any offset of the free parameters drops out
  // Under the null (free parameters off, no effect) it rejects at alpha.
  const Eigen::VectorXd white = Eigen::VectorXd::Constant(c.n, 0.02 * 0.02);
  auto draw = [&](double theta, const Eigen::MatrixXd& J, const Eigen::VectorXd& je) {
    Eigen::VectorXd rr = -theta * je + 0.5 * J.col(1) + c.Noise() + c.White();
    std::vector<Eigen::VectorXd> noise;
    for (int s = 0; s < 4; ++s) noise.push_back(c.Noise());
    return ScoreOmittedEffectHeldOut(rr, J, held, je, noise, white);
  };
  int rejected = 0;
  const int reps = 2000;
  for (int k = 0; k < reps; ++k) rejected += draw(0, c.Jp, c.je).p_value < 0.05;
  CHECK(rejected / double(reps) > 0.02);
  CHECK(rejected / double(reps) < 0.07);
  // A third parameter that only the held rows determine (a grid parameter
  // with the reinforced tests held out): left free there, still alpha.
  Eigen::MatrixXd J3(c.n, 3);
  J3 << c.Jp, Eigen::VectorXd::Zero(c.n);
  for (int i = 40; i < c.n; ++i) J3(i, 2) = std::cos(0.3 * i);
  CHECK((HeldOutPrediction(J3, held) * J3).norm() < 1e-9);
  rejected = 0;
  for (int k = 0; k < reps; ++k) rejected += draw(0, J3, c.je).p_value < 0.05;
  CHECK(rejected / double(reps) > 0.02);
  CHECK(rejected / double(reps) < 0.07);
  // With the effect: found, and its strength recovered within its error.
  const OmittedEffectScore t = draw(2.0, c.Jp, c.je);
  CHECK(t.identifiable);
  CHECK(t.p_value < 1e-3);
  CHECK(t.strength == Approx(2.0).margin(3 * t.strength_se));
  for (int i = 0; i < 40; ++i) CHECK(t.removed[i] == 0);
  // Bad input: every row held, none held, the wrong length.
  const std::vector<Eigen::VectorXd> nz = {c.Noise(), c.Noise()};
  CHECK_THROWS_WITH(ScoreOmittedEffectHeldOut(r, c.Jp, std::vector<bool>(c.n, true), c.je, nz, {}),
                    Contains("hold out some rows and fit the others"));
  CHECK_THROWS_WITH(ScoreOmittedEffectHeldOut(r, c.Jp, std::vector<bool>(c.n, false), c.je, nz, {}),
                    Contains("hold out some rows and fit the others"));
  CHECK_THROWS_AS(ScoreOmittedEffectHeldOut(r, c.Jp, std::vector<bool>(3, true), c.je, nz, {}),
                  std::invalid_argument);
}

TEST_CASE("held-out score test: what the fitted rows' parameters mimic, the held rows show",
          "[diagnosis]") {
  // The effect looks exactly like the friction on the fitted rows (the
  // full-sample projection of it is small there) and turns the other way on
  // the held ones: the fit to the fitted rows absorbs it into the friction,
  // whose prediction then misses the held rows.
  LinearCase c;
  std::vector<bool> held(c.n, false);
  for (int i = 40; i < c.n; ++i) held[i] = true;
  Eigen::VectorXd je = c.Jp.col(1);
  for (int i = 40; i < c.n; ++i) je[i] = c.Jp(39, 1) - 0.5 * (c.Jp(i, 1) - c.Jp(39, 1));
  const Eigen::VectorXd white = Eigen::VectorXd::Constant(c.n, 0.02 * 0.02);
  Eigen::VectorXd r = -1.0 * je + c.Noise() + c.White();
  std::vector<Eigen::VectorXd> noise;
  for (int s = 0; s < 6; ++s) noise.push_back(c.Noise());
  const OmittedEffectScore h = ScoreOmittedEffectHeldOut(r, c.Jp, held, je, noise, white);
  CHECK(h.identifiable);
  CHECK(h.p_value < 0.01);
  CHECK(h.strength == Approx(1.0).margin(3 * h.strength_se));
  // An effect only on the fitted rows that the free parameters there do not
  // follow leaves the held prediction alone: nothing to test on them.
  Eigen::VectorXd only_fitted = Eigen::VectorXd::Zero(c.n);
  for (int i = 0; i < 40; ++i) only_fitted[i] = std::sin(0.9 * i);
  only_fitted.head(40) = ProjectOut(c.Jp.topRows(40), only_fitted.head(40));
  CHECK_FALSE(ScoreOmittedEffectHeldOut(r, c.Jp, held, only_fitted, noise, white).identifiable);
  // One that pulls them (a friction-like response on the fitted rows only):
  // their prediction of the held rows carries it, so it is tested there.
  Eigen::VectorXd pulls = Eigen::VectorXd::Zero(c.n);
  pulls.head(40) = c.Jp.col(1).head(40);
  const Eigen::VectorXd rp = -1.0 * pulls + c.Noise() + c.White();
  const OmittedEffectScore p = ScoreOmittedEffectHeldOut(rp, c.Jp, held, pulls, noise, white);
  CHECK(p.identifiable);
  CHECK(p.p_value < 0.01);
}

TEST_CASE(
    "omitted-effect score test: a fingerprint the free parameters reproduce is not identifiable",
    "[diagnosis]") {
  LinearCase c;
  const Eigen::VectorXd je = 2.0 * c.Jp.col(0) - c.Jp.col(1);
  const Eigen::VectorXd r = c.Noise();
  const OmittedEffectScore t = ScoreOmittedEffect(r, c.Jp, je, {c.Noise(), c.Noise()}, {});
  CHECK_FALSE(t.identifiable);
  CHECK(t.statistic == 0);
  // M r is orthogonal to the columns of Jp.
  const Eigen::VectorXd m = ProjectOut(c.Jp, r);
  CHECK(std::fabs(c.Jp.col(0).dot(m)) < 1e-10);
  CHECK(std::fabs(c.Jp.col(1).dot(m)) < 1e-10);
  CHECK_THROWS_AS(ScoreOmittedEffect(r, c.Jp, je, {}, {}), std::invalid_argument);
}

TEST_CASE("linearised boundary fingerprints: dq = (dq/dsigma3 + 1) sigma_m and -(dq/dsigma3) u",
          "[diagnosis]") {
  // Curves q = 100 e + b sigma3 (slope b exactly), eps_v = -0.2 e (dilating),
  // radius 30 mm: the formulas by hand.
  const double b = 0.8, r0 = 0.03;
  std::vector<TestFit> fits;
  for (int layers : {0, 1})
    for (double s3 : {50.0, 100.0, 200.0}) {
      if (layers == 1 && s3 != 100.0) continue;  // one pressure only: the plain slope
      TestFit f;
      f.sigma3_kpa = s3;
      f.layers = layers;
      for (int k = 0; k <= 10; ++k) {
        const double e = 0.01 * k;
        f.grid.push_back(e);
        f.sim.push_back(100 * e + b * s3 + 7 * layers);
        f.sim_volumetric.push_back(-0.2 * e);
      }
      f.sim_radius_m = r0;
      fits.push_back(f);
    }
  for (size_t t = 0; t < fits.size(); ++t) {
    const std::vector<double> slope = DeviatorSlopeOverConfinement(fits, t);
    REQUIRE(slope.size() == fits[t].grid.size());
    for (double v : slope) CHECK(v == Approx(b));
  }
  std::vector<double> dq;
  REQUIRE(LinearisedBoundaryResponse("membrane_restraint", 2000, fits, &dq));
  REQUIRE(dq.size() == 4 * 11);
  for (size_t t = 0; t < fits.size(); ++t)
    for (size_t k = 0; k < 11; ++k) {
      const double e = fits[t].grid[k];
      const double r = r0 * std::sqrt((1 + 0.2 * e) / (1 - e));
      CHECK(dq[t * 11 + k] == Approx((b + 1) * 2000 * (r - r0) / (r0 * r) / 1e3).margin(1e-12));
    }
  REQUIRE(LinearisedBoundaryResponse("undrained_pore_pressure", 3e6, fits, &dq));
  for (size_t t = 0; t < fits.size(); ++t)
    for (size_t k = 0; k < 11; ++k)  // u < 0 (dilation): q rises
      CHECK(dq[t * 11 + k] == Approx(-b * 3e6 * (-0.2 * fits[t].grid[k]) / 1e3).margin(1e-12));
  // What it cannot do: other effects, curves without volumetric strain, a
  // single pressure and no plain tests.
  CHECK(!LinearisedBoundaryResponse("platen_friction", 0.3, fits, &dq));
  std::vector<TestFit> dry = fits;
  dry[2].sim_volumetric.clear();
  CHECK(!LinearisedBoundaryResponse("membrane_restraint", 2000, dry, &dq));
  const std::vector<TestFit> lone = {fits.back()};
  CHECK(DeviatorSlopeOverConfinement(lone, 0).empty());
  CHECK(!LinearisedBoundaryResponse("membrane_restraint", 2000, lone, &dq));
}

TEST_CASE("linearised pore-pressure response agrees with the DEM's finite difference",
          "[diagnosis]") {
  // A strong effect on a small specimen, where the finite difference stands
  // well above the trajectory divergence: the first-order response from the
  // base runs must have its shape (correlation) and sign. Not its size: at
  // the typical strength the pore pressure moves the confinement by tens of
  // percent and the dilation responds (the finite difference is a secant);
  // measured rms ratios linearised / finite difference 0.4-4.9
  // (docs/diagnosis.md), which is why the model step's Jacobian column of
  // such an effect is a finite difference.
  const std::string cache = Fresh("linearised_fd").string();
  auto run = [&](double s3, double k) {
    DemRequest rq;
    rq.sigma3_kpa = s3;
    rq.scale = 4;
    rq.strain = 0.10;
    if (k > 0) rq.effects = {{"undrained_pore_pressure", {{"fluid_modulus_over_porosity", k}}}};
    const DemResult r = RunDemRequest(rq, cache, 1);
    REQUIRE(r.ok);
    REQUIRE(r.volumetric.size() == r.strain.size());
    TestFit f;
    f.sigma3_kpa = s3;
    f.grid = r.strain;
    f.sim = r.value;
    f.sim_volumetric = r.volumetric;
    f.sim_radius_m = r.radius_m;
    return f;
  };
  const double k = 3e6;
  const std::vector<TestFit> base = {run(50, 0), run(200, 0)};
  const TestFit with = run(50, k);
  std::vector<double> lin;
  REQUIRE(LinearisedBoundaryResponse("undrained_pore_pressure", k, base, &lin));
  const size_t n = base[0].grid.size();
  double dot = 0, ff = 0, ll = 0;
  for (size_t i = 0; i < n; ++i) {
    const double fd = with.sim[i] - base[0].sim[i];
    dot += fd * lin[i];
    ff += fd * fd;
    ll += lin[i] * lin[i];
  }
  INFO("rms finite difference " << std::sqrt(ff / n) << " kPa, linearised " << std::sqrt(ll / n)
                                << " kPa, correlation " << dot / std::sqrt(ff * ll));
  CHECK(std::sqrt(ff / n) > 5.0);  // a real response, not noise
  CHECK(dot / std::sqrt(ff * ll) > 0.8);
}

TEST_CASE("BIC and the F tail against closed forms", "[diagnosis]") {
  CHECK(GaussianBic(10.0, 10, 2) == Approx(10 * std::log(1.0) + 2 * std::log(10.0)));
  // F(1, d2) tail at t^2 is the two-sided Student-t tail: d2 = 1 -> Cauchy.
  CHECK(FUpperTail(1.0, 1, 1) == Approx(0.5).epsilon(1e-9));
  CHECK(FUpperTail(0.0, 1, 3) == 1.0);
}

namespace {
const char* kLab =
    "sigma3_kPa,layers,axial_strain,deviator_stress_kPa\n"
    "50,0,0,0\n50,0,0.05,40\n50,0,0.10,60\n50,0,0.15,70\n";
}  // namespace

TEST_CASE("diagnose: bad input is refused before any run, naming the problem",
          "[diagnosis][inputs]") {
  const fs::path dir = Fresh("diagnose_inputs");
  const LabData lab = ParseLabCsv(kLab, "lab.csv");
  DiagnosisJobOptions o;
  o.out_dir = (dir / "out").string();
  o.quiet = true;
  o.effects = {"membrane_restrain"};
  CHECK_THROWS_WITH(
      RunDiagnosis(lab, ModelParameters{}, o),
      Contains("unknown effect 'membrane_restrain'") && Contains("membrane_restraint"));
  o.effects = {};
  o.free = {"clay.frction"};
  CHECK_THROWS_WITH(RunDiagnosis(lab, ModelParameters{}, o),
                    Contains("unknown free parameter 'clay.frction'"));
  o.free = {};
  o.noise_seeds = {1, 2, 3};
  CHECK_THROWS_WITH(RunDiagnosis(lab, ModelParameters{}, o), Contains("also a packing seed"));
  o.noise_seeds = {2, 3};
  CHECK_THROWS_WITH(RunDiagnosis(lab, ModelParameters{}, o),
                    Contains("at least three noise seeds"));
  o.noise_seeds = {2, 3, 4, 5};
  // A test the model cannot run.
  const LabData eleven = ParseLabCsv(
      "sigma3_kPa,layers,axial_strain,deviator_stress_kPa\n50,11,0,0\n50,11,0.05,40\n"
      "50,11,0.10,60\n50,11,0.15,70\n",
      "eleven.csv");
  CHECK_THROWS_WITH(
      RunDiagnosis(eleven, ModelParameters{}, o),
      Contains("cannot run") && Contains("0 to 10 geogrid layers") && Contains("eleven.csv"));
  // Parameters outside the calibration's bounds: the params do not match.
  ModelParameters p;
  p.clay.friction = 50;
  CHECK_THROWS_WITH(RunDiagnosis(lab, p, o), Contains("params file") && Contains("clay.friction"));
  // An effect the params file already switches on is part of the model.
  ModelParameters with_effect;
  with_effect.effects = {{"platen_friction", {{"friction", 0.2}}}};
  o.effects = {"platen_friction"};
  CHECK_THROWS_WITH(RunDiagnosis(lab, with_effect, o),
                    Contains("'platen_friction' is already on in the params file"));
  o.effects = {};
  CHECK(!fs::exists(dir / "out" / "journal.csv"));
  // The command line: reinforced recordings need a params file with the grid.
  std::ofstream(dir / "lab2.csv") << "sigma3_kPa,layers,axial_strain,deviator_stress_kPa\n"
                                     "50,2,0,0\n50,2,0.05,40\n50,2,0.10,60\n50,2,0.15,70\n";
  std::ofstream(dir / "clay.toml") << "[clay]\nfriction = 0.5\n";
  const std::string cmd = std::string(DEMCAL_BINARY) + " diagnose --lab " +
                          (dir / "lab2.csv").string() + " --params " +
                          (dir / "clay.toml").string() + " --out " + (dir / "o").string() + " > " +
                          (dir / "log").string() + " 2>&1";
  CHECK(Shell(cmd) != 0);
  CHECK_THAT(Slurp(dir / "log"), Contains("[geogrid]") && Contains("does not match"));
  // A hold-out that selects nothing, from the command line of both sides of
  // a cross-validation, before any run.
  std::ofstream(dir / "lab3.csv") << "sigma3_kPa,layers,axial_strain,deviator_stress_kPa\n"
                                     "50,0,0,0\n50,0,0.05,40\n50,0,0.10,60\n50,0,0.15,70\n"
                                     "100,0,0,0\n100,0,0.05,70\n100,0,0.10,90\n100,0,0.15,99\n";
  for (const std::string sub : {"diagnose", "calibrate"}) {
    const std::string c = std::string(DEMCAL_BINARY) + " " + sub + " --lab " +
                          (dir / "lab3.csv").string() +
                          (sub == "diagnose" ? " --params " + (dir / "clay.toml").string() : "") +
                          " --hold-out sigma3=75 --out " + (dir / ("h" + sub)).string() + " > " +
                          (dir / "log").string() + " 2>&1";
    CHECK(Shell(c) != 0);
    CHECK_THAT(Slurp(dir / "log"),
               Contains("--hold-out sigma3=75 selects no recorded test") && Contains("50, 100"));
    CHECK(!fs::exists(dir / ("h" + sub) / "journal.csv"));
  }
  // --limits-only is no model step: a model step asked for beside it is a
  // contradiction, refused before any run.
  const std::string lim = std::string(DEMCAL_BINARY) + " diagnose --lab " +
                          (dir / "lab3.csv").string() + " --params " +
                          (dir / "clay.toml").string() + " --limits-only --max-effects 1 --out " +
                          (dir / "lim").string() + " > " + (dir / "log").string() + " 2>&1";
  CHECK(Shell(lim) != 0);
  CHECK_THAT(Slurp(dir / "log"), Contains("--max-effects excludes --limits-only"));
  CHECK(!fs::exists(dir / "lim" / "journal.csv"));
}

TEST_CASE("diagnose-selftest: recordings on the model's packings only when asked for",
          "[diagnosis][inputs]") {
  SelftestOptions o;
  o.truth_seeds = {1};
  o.diagnosis.packing_seeds = {1};
  std::string error;
  CHECK_FALSE(o.IsValid(&error));
  CHECK_THAT(error, Contains("must differ") && Contains("--common-packings"));
  o.common_packings = true;
  CHECK(o.IsValid(&error));
  o.truth_seeds = {1, 2};  // common, but not the same seeds
  CHECK_FALSE(o.IsValid(&error));
  CHECK_THAT(error, Contains("must be the model's packing seeds"));
}

TEST_CASE("diagnose on recordings without a concealed effect reports nothing missing, and resumes",
          "[diagnosis][slow]") {
  // Small and quick: ~400 particles, 10% strain, two plain tests, recordings
  // by demcal on another packing with 1 kPa noise, diagnosed at the true
  // parameters with three candidates.
  const fs::path dir = Fresh("diagnose_null");
  SelftestOptions o;
  o.sigma3_kpa = {50, 200};
  o.layers = {0};
  o.effects = {"membrane_restraint"};  // not run: the null case only
  o.calibrate = false;
  o.out_dir = dir.string();
  o.diagnosis.scale = 4;
  o.diagnosis.strain = 0.10;
  o.diagnosis.noise_seeds = {2, 3, 4};
  o.diagnosis.free = {"clay.friction", "clay.effective_modulus"};
  o.diagnosis.effects = {"platen_friction", "membrane_restraint", "undrained_pore_pressure"};
  o.diagnosis.quiet = true;
  o.diagnosis.report = false;
  o.diagnosis.cache_dir = (dir / "cache").string();
  const SyntheticLabOptions so = SmallPlainLab(o.diagnosis.cache_dir);
  const std::string csv = MakeSyntheticLab(ModelParameters{}, so).csv;
  const LabData lab = ParseLabCsv(csv, "synthetic");
  DiagnosisJobOptions d = o.diagnosis;
  d.reveal_candidates = 0;
  d.out_dir = (dir / "diagnose").string();
  const DiagnosisSummary s = RunDiagnosis(lab, ModelParameters{}, d);
  CHECK(s.verdict.empty());
  CHECK(s.steps.empty());
  REQUIRE(s.ranking.size() == 3);
  for (const auto& c : s.ranking) CHECK(!(c.admissible && c.p_value < d.alpha));
  // The boundary effects' fingerprints come from the base run (two plain
  // pressures give dq/dsigma3); platen friction's from a second run.
  for (const auto& c : s.ranking) {
    INFO(c.effect);
    CHECK(c.fingerprint_method ==
          (c.effect == "platen_friction" ? "finite_difference" : "linearised"));
    CHECK(c.above_chaos);
    // Every scored candidate has a detection limit beyond neutral, and an
    // effect said to be unobservable says why.
    if (c.identifiable) CHECK(c.detection_limit > 0);
    CHECK(c.observable == c.not_observable.empty());
  }
  REQUIRE(s.before.size() == 2);
  CHECK(s.after[0].rmse_kpa == s.before[0].rmse_kpa);
  CHECK(s.windows.size() >= 4);
  const nlohmann::json j = nlohmann::json::parse(Slurp(dir / "diagnose" / "diagnosis.json"));
  for (const char* key : {"located", "ranking", "verdict", "rmse_before_kPa", "rmse_after_kPa",
                          "bic_before", "bic_after"})
    CHECK(j.contains(key));
  CHECK(j["verdict"]["effect"].is_null());
  // Resumed: every run from the journal, the same statistics; the same
  // recordings with Windows line endings, and the report says so.
  d.resume = true;
  d.report = true;
  std::string crlf;
  for (char ch : csv) crlf += ch == '\n' ? std::string("\r\n") : std::string(1, ch);
  const LabData windows = ParseLabCsv(crlf, "synthetic-crlf.csv");
  REQUIRE(windows.warnings.size() == 1);
  const DiagnosisSummary r = RunDiagnosis(windows, ModelParameters{}, d);
  CHECK(r.dem_runs == 0);
  CHECK_THAT(Slurp(dir / "diagnose" / "report.md"),
             Contains("synthetic-crlf.csv: Windows line endings (CRLF)"));
  CHECK(nlohmann::json::parse(Slurp(dir / "diagnose" / "diagnosis.json"))["lab_warnings"][0] ==
        windows.warnings[0]);
  REQUIRE(r.ranking.size() == s.ranking.size());
  for (size_t k = 0; k < r.ranking.size(); ++k) {
    CHECK(r.ranking[k].effect == s.ranking[k].effect);
    CHECK(r.ranking[k].statistic == s.ranking[k].statistic);
  }
}

TEST_CASE("diagnose: a candidate is judged against the same refit without it",
          "[diagnosis][slow]") {
  // Recordings without any effect, diagnosed from a friction 50% too high,
  // the best candidate let through (alpha 0.49): the model step must refit the
  // friction alone first (the null refit) and keep the candidate only if it
  // beats that refit by the BIC margin, not merely the poor start.
  WrongFrictionCase w(Fresh("diagnose_null_refit"));
  const fs::path dir = w.dir;
  DiagnosisJobOptions& d = w.d;
  const DiagnosisSummary s = RunDiagnosis(w.lab, w.start, d);
  REQUIRE(s.steps.size() == 1);
  const ModelStep& st = s.steps[0];
  CHECK(st.null_evaluations >= 1);
  CHECK(st.fits_null.size() == 2);
  // Refitting the wrong friction alone recovers most of the misfit.
  CHECK(st.bic_null < st.bic_before - 2);
  CHECK(st.kept ==
        (st.bic_after <= std::min(st.bic_before, st.bic_null) - d.min_bic_drop && st.value > 0));
  // The recordings have no effect: nothing may be kept.
  CHECK(!st.kept);
  CHECK(s.verdict.empty());
  const nlohmann::json j = nlohmann::json::parse(Slurp(dir / "diagnose" / "diagnosis.json"));
  CHECK(j["steps"][0]["bic_null_refit"].get<double>() == st.bic_null);
  CHECK(j["steps"][0]["rmse_null_refit_kPa"].size() == 2);
  // Fingerprints are taken at each effect's typical strength, also where its
  // upper bound is below typical / free_step (membrane: 2000 N/m, bound 5000).
  for (const auto& c : s.ranking) {
    const EffectParameter& q = FindEffect(c.effect)->parameters.front();
    INFO(c.effect);
    CHECK(c.step == Approx(std::min(q.upper, q.neutral + q.typical)).epsilon(1e-12));
  }
}

TEST_CASE("diagnose: refit_candidates refits every significant candidate and takes the lowest BIC",
          "[diagnosis][slow]") {
  // The set-up of the test above with five candidates that all strengthen
  // the specimen, as the friction 50% too high does: refitted one by one on
  // one journal, first the best-ranked only, then every significant one.
  // Which of them pass at alpha 0.49 depends on the packing (physics version
  // 1: the last three; version 2: membrane and platen friction), so all five
  // are offered and the test needs any two.
  WrongFrictionCase w(Fresh("diagnose_refit_candidates"));
  const fs::path dir = w.dir;
  DiagnosisJobOptions& d = w.d;
  d.effects = {"membrane_restraint", "platen_friction", "undrained_pore_pressure",
               "rolling_resistance", "suction_cohesion"};
  const DiagnosisSummary s = RunDiagnosis(w.lab, w.start, d);
  REQUIRE(s.steps.size() == 1);
  const ModelStep& st = s.steps[0];
  CHECK(st.alternatives.empty());
  // Every significant candidate refitted, on the same journal: the null
  // refit and the best-ranked candidate's refit are the ones above, bit for
  // bit, and the step takes the lowest BIC of the refits.
  d.resume = true;
  d.refit_candidates = 3;
  d.next_tests = DiagnosisOptions{}.next_tests;
  const DiagnosisSummary m = RunDiagnosis(w.lab, w.start, d);
  std::vector<std::string> significant;
  for (const auto& c : m.ranking)
    if (c.admissible && c.p_value < d.alpha && significant.size() < 3)
      significant.push_back(c.effect);
  REQUIRE(significant.size() >= 2);
  REQUIRE(m.steps.size() == 1);
  const ModelStep& mt = m.steps[0];
  CHECK(mt.bic_null == st.bic_null);
  CHECK(mt.bic_before == st.bic_before);
  std::vector<std::string> tried = {mt.effect};
  double bic_of_best_ranked = mt.effect == significant[0] ? mt.bic_after : NAN;
  for (const auto& a : mt.alternatives) {
    tried.push_back(a.effect);
    CHECK(mt.bic_after <= a.bic_after);
    if (a.effect == significant[0]) bic_of_best_ranked = a.bic_after;
  }
  std::sort(tried.begin(), tried.end());
  std::sort(significant.begin(), significant.end());
  CHECK(tried == significant);
  CHECK(bic_of_best_ranked == st.bic_after);
  CHECK(mt.kept ==
        (mt.bic_after <= std::min(mt.bic_before, mt.bic_null) - d.min_bic_drop && mt.value > 0));
  CHECK(!mt.kept);  // still nothing in the recordings
  const nlohmann::json jm = nlohmann::json::parse(Slurp(dir / "diagnose" / "diagnosis.json"));
  CHECK(jm["steps"][0]["alternatives"].size() == mt.alternatives.size());
  // Not kept: the top two (two contenders within 2 of BIC, or the effect
  // and no effect) are not separated, and the advice simulates the menu's
  // further tests on the DEM at both.
  Explanation a, b;
  std::string why;
  if (ConfusablePair(m.steps, d.min_bic_drop, &a, &b, &why)) {
    REQUIRE(m.next_test.size() == 1);
    const NextTestAdvice& adv = m.next_test.front();
    CHECK(adv.a == a.effect);
    CHECK(adv.b == b.effect);
    REQUIRE(!adv.rows.empty());
    for (const auto& r : adv.rows) {
      INFO(r.test.words << ": " << r.error);
      CHECK(r.ok);
      CHECK(std::isfinite(r.separation));
      CHECK(r.separation <= r.separation_before_refit + 1e-9);
    }
    CHECK(jm["next_test"]["tests"].size() == adv.rows.size());
    CHECK_THAT(m.plain_words, Contains("These recordings do not separate"));
  } else {
    CHECK(m.next_test.empty());
  }
  // Out of range: refused by name.
  d.refit_candidates = 0;
  std::string error;
  CHECK_FALSE(d.IsValid(&error));
  CHECK(error.find("refit_candidates") != std::string::npos);
}

TEST_CASE("diagnose: a polished refit runs differences at its point and reports their error",
          "[diagnosis][slow]") {
  // The set-up of the tests above; first without a polish, then the same
  // journal with one finite-difference iteration after each refit.
  WrongFrictionCase w(Fresh("diagnose_polish"));
  DiagnosisJobOptions& d = w.d;
  const DiagnosisSummary s = RunDiagnosis(w.lab, w.start, d);
  REQUIRE(s.steps.size() == 1);
  const ModelStep& st = s.steps[0];
  CHECK(st.se_method == "linearised at the start");
  CHECK(st.se == s.ranking.front().estimate_se);
  d.resume = true;
  d.polish_iterations = 1;
  const DiagnosisSummary p = RunDiagnosis(w.lab, w.start, d);
  REQUIRE(p.steps.size() == 1);
  const ModelStep& pt = p.steps[0];
  CHECK(pt.effect == st.effect);
  CHECK(pt.bic_before == st.bic_before);  // the journal's runs, bit for bit
  // The polish adds at least the differences of its Jacobian (two free
  // parameters: friction and the effect) to each refit.
  CHECK(pt.evaluations >= st.evaluations + 2);
  CHECK(pt.null_evaluations >= st.null_evaluations + 1);
  CHECK(pt.se_method == "refit Jacobian");
  CHECK(std::isfinite(pt.se));
  CHECK(pt.se > 0);
  const nlohmann::json j = nlohmann::json::parse(Slurp(w.dir / "diagnose" / "diagnosis.json"));
  CHECK(j["steps"][0]["standard_error_method"] == "refit Jacobian");
  CHECK(j["steps"][0]["standard_error"].get<double>() == pt.se);
  d.polish_iterations = -1;
  std::string error;
  CHECK_FALSE(d.IsValid(&error));
  CHECK(error.find("polish_iterations") != std::string::npos);
}

TEST_CASE("demcal effects --json lists every effect, its parameters and geogrid_only",
          "[diagnosis][inputs]") {
  const fs::path dir = Fresh("effects_json");
  REQUIRE(Shell(std::string(DEMCAL_BINARY) + " effects --json > " + (dir / "e.json").string()) ==
          0);
  const nlohmann::json j = nlohmann::json::parse(Slurp(dir / "e.json"));
  REQUIRE(j.size() == EffectTable().size());
  for (const auto& e : j) {
    const EffectDefinition* d = FindEffect(e["name"].get<std::string>());
    REQUIRE(d);
    INFO(d->name);
    CHECK(e["geogrid_only"].get<bool>() == d->geogrid_only);
    CHECK(e["geogrid_only"].get<bool>() == (d->name.rfind("grid_interface_", 0) == 0));
    REQUIRE(e["parameters"].size() == d->parameters.size());
    for (const auto& p : e["parameters"])
      for (const char* k : {"name", "unit", "neutral", "lower", "upper"}) CHECK(p.contains(k));
  }
}

TEST_CASE("diagnose's pre-screen stops a candidate on the middle sigma3's tests, nothing else",
          "[diagnosis][slow]") {
  // No model step: the fingerprints and the score tests only. Run with no
  // pre-screen, with one that stops every finite-difference candidate, and
  // with the default (platen friction's response is well above the chaos).
  const fs::path dir = Fresh("diagnose_prescreen");
  DiagnosisJobOptions d = SmallFrictionDiagnosis(dir);
  d.max_effects = 0;
  d.report = false;
  const LabData lab =
      ParseLabCsv(MakeSyntheticLab(ModelParameters{}, SmallPlainLab(d.cache_dir)).csv, "synthetic");
  auto run = [&](double prescreen, const char* out) {
    DiagnosisJobOptions o = d;
    o.prescreen_signal_to_chaos = prescreen;
    o.out_dir = (dir / out).string();
    return RunDiagnosis(lab, ModelParameters{}, o);
  };
  auto find = [](const DiagnosisSummary& s, const std::string& e) {
    for (const auto& c : s.ranking)
      if (c.effect == e) return c;
    FAIL("no " << e);
    return CandidateScore{};
  };
  const DiagnosisSummary none = run(0, "none"), all = run(1e6, "all"),
                         dflt = run(DiagnosisJobOptions{}.prescreen_signal_to_chaos, "default");
  // Two plain tests: the pre-screen's is the 200 kPa one (the upper middle).
  const CandidateScore pf_none = find(none, "platen_friction"),
                       pf_all = find(all, "platen_friction"),
                       pf_dflt = find(dflt, "platen_friction");
  CHECK(pf_none.fingerprint_method == "finite_difference");
  CHECK(pf_all.fingerprint_method == "prescreened");
  CHECK(!pf_all.admissible);
  CHECK(pf_all.signal_to_chaos > 1.2);  // on the 200 kPa test alone
  CHECK(pf_all.fingerprint_rms_kpa > 0);
  // Stopped: its 50 kPa run is not made (one test on one fingerprint seed).
  CHECK(all.dem_runs == none.dem_runs - 1);
  // Let through: the same runs and bit-identical statistics.
  CHECK(pf_dflt.fingerprint_method == "finite_difference");
  CHECK(dflt.dem_runs == none.dem_runs);
  CHECK(pf_dflt.statistic == pf_none.statistic);
  CHECK(pf_dflt.signal_to_chaos == pf_none.signal_to_chaos);
  // The linearised candidates are not pre-screened.
  for (const char* e : {"membrane_restraint", "undrained_pore_pressure"}) {
    INFO(e);
    CHECK(find(all, e).fingerprint_method == "linearised");
    CHECK(find(all, e).statistic == find(none, e).statistic);
  }
  DiagnosisJobOptions bad = d;
  bad.prescreen_signal_to_chaos = -1;
  std::string err;
  CHECK(!bad.IsValid(&err));
  CHECK(err.find("prescreen_signal_to_chaos") != std::string::npos);
}

TEST_CASE("diagnose compares the volumetric strain where the recordings have it",
          "[diagnosis][slow]") {
  // Recordings with a volume gauge (synthetic, drained): the located
  // windows come for q and for eps_v, the boundary effects' fingerprints are
  // finite differences (their linearisation knows q only), and with the
  // volume change ignored the windows are q's alone.
  const fs::path dir = Fresh("diagnose_volumetric");
  SyntheticLabOptions so = SmallPlainLab((dir / "cache").string());
  so.volumetric = true;
  const std::string csv = MakeSyntheticLab(ModelParameters{}, so).csv;
  CHECK_THAT(csv, Contains("volumetric_strain") && Contains("# noise_volumetric: 0.0001"));
  const LabData lab = ParseLabCsv(csv, "synthetic");
  REQUIRE(lab.tests.size() == 2);
  REQUIRE(lab.tests[0].volumetric_strain.size() == lab.tests[0].axial_strain.size());
  DiagnosisJobOptions d;
  d.scale = 4;
  d.strain = 0.10;
  d.noise_seeds = {2, 3, 4};
  d.free = {"clay.friction", "clay.effective_modulus"};
  d.effects = {"membrane_restraint", "platen_friction"};
  d.reveal_candidates = 0;
  d.quiet = true;
  d.report = false;
  d.cache_dir = so.cache_dir;
  d.out_dir = (dir / "with").string();
  const DiagnosisSummary s = RunDiagnosis(lab, ModelParameters{}, d);
  size_t q = 0, ev = 0;
  for (const auto& w : s.windows) (w.observable == "volumetric_strain" ? ev : q) += 1;
  CHECK(q >= 4);
  CHECK(ev == q);  // the same windows, per observable
  for (const auto& c : s.ranking) CHECK(c.fingerprint_method == "finite_difference");
  CHECK(s.verdict.empty());  // at the true parameters: nothing missing
  const nlohmann::json j = nlohmann::json::parse(Slurp(dir / "with" / "diagnosis.json"));
  bool seen = false;
  for (const auto& w : j["windows"]) seen = seen || w["observable"] == "volumetric_strain";
  CHECK(seen);
  d.use_volumetric = false;
  d.out_dir = (dir / "without").string();
  const DiagnosisSummary t = RunDiagnosis(lab, ModelParameters{}, d);
  for (const auto& w : t.windows) CHECK(w.observable == "deviator_stress");
  CHECK(t.windows.size() == q);
}

TEST_CASE(
    "diagnose names a concealed pore pressure from the volume change, keeps it, and "
    "params_after reruns the refitted model",
    "[diagnosis][slow]") {
  // The suite's lighter self-test: recordings with the undrained pore
  // pressure on at twice its typical strength and a volume gauge, diagnosed
  // from the true clay parameters without it (friction free). On q alone the
  // pore pressure is not identifiable from the clay parameters
  // (docs/studies/diagnosis_selftest.md); with eps_v it must be named, refitted and kept.
  const fs::path dir = Fresh("diagnose_pore_pressure");
  SyntheticLabOptions so = SmallPlainLab((dir / "cache").string());
  so.volumetric = true;
  const double truth = 6e6;
  so.effects = {{"undrained_pore_pressure", {{"fluid_modulus_over_porosity", truth}}}};
  const LabData lab = ParseLabCsv(MakeSyntheticLab(ModelParameters{}, so).csv, "synthetic");
  const DiagnosisJobOptions d = SmallFrictionDiagnosis(dir);
  const DiagnosisSummary s = RunDiagnosis(lab, ModelParameters{}, d);
  REQUIRE(!s.ranking.empty());
  CHECK(s.ranking.front().effect == "undrained_pore_pressure");
  CHECK(s.ranking.front().p_value < d.alpha);
  REQUIRE(s.steps.size() == 1);
  const ModelStep& st = s.steps[0];
  INFO("K_w/n refitted " << st.value << " Pa (truth " << truth << "), BIC " << st.bic_before
                         << " -> " << st.bic_after << " (null refit " << st.bic_null << ")");
  CHECK(st.effect == "undrained_pore_pressure");
  CHECK(st.kept);
  REQUIRE(s.verdict.size() == 1);
  CHECK(st.value == Approx(truth).epsilon(0.25));
  // The interval from the profile holds the truth and excludes no pore
  // pressure at all; the report and diagnosis.json carry it.
  INFO("interval " << DescribeInterval(st));
  CHECK(st.interval.method == "profile");
  CHECK(st.interval.profile.size() >= 5);
  CHECK(st.interval.lo <= truth);
  CHECK(truth <= st.interval.hi);
  CHECK(!st.interval.open_below);
  const auto json = nlohmann::json::parse(Slurp(dir / "diagnose" / "diagnosis.json"));
  CHECK(json["steps"][0]["interval"]["lo"].get<double>() == st.interval.lo);
  CHECK(json["steps"][0]["interval"]["method"] == "profile");
  CHECK_THAT(Slurp(dir / "diagnose" / "report.md"), Contains("Pa from the profile"));
  // params_after.toml holds the kept effect at the refitted value.
  const ModelParameters after =
      ParseParamsToml(Slurp(dir / "diagnose" / "params_after.toml"), "params_after.toml");
  REQUIRE(after.effects.size() == 1);
  CHECK(after.effects[0].name == "undrained_pore_pressure");
  CHECK(after.effects[0].values.at("fluid_modulus_over_porosity") == st.value);
  CHECK(after.clay.friction == s.params_after.clay.friction);
}

TEST_CASE("diagnose serves its base and noise runs from the calibration's journal, bit for bit",
          "[diagnosis][resume][slow]") {
  // A calibration's validation (packing 1) and robustness reruns (2-4) at
  // a bond strength the log unit map moves by an ulp; then a diagnosis of
  // its calibrated.toml at packings 1 and 2-4, offered that journal.
  const fs::path dir = Fresh("diagnose_reuse_calibration");
  const std::string cache = (dir / "cache").string();
  const LabData lab =
      ParseLabCsv(MakeSyntheticLab(ModelParameters{}, SmallPlainLab(cache)).csv, "synthetic");
  const std::vector<std::string> free = {"clay.bond_tensile_strength"};
  ParameterSpace unit = DefaultParameterSpace();
  unit.SetFree(free);
  double strength = 0;
  for (int k = 1; k < 1000 && strength == 0; ++k) {
    const double x = 15e3 + k * 1.2345678901;
    if (unit.FromUnit(unit.ToUnit({x}))[0] != x) strength = x;
  }
  REQUIRE(strength != 0);  // a value that does not survive the round trip unpinned
  CalibrationConfig c = ParseCalibrationToml(
      "[calibration]\nscale = 4\nstrain = 0.10\nnoise_probes = 0\n"
      "robustness_seeds = [2, 3, 4]\nstages = [\"validation\"]\n",
      "v.toml");
  ModelParameters start;
  start.clay.bond_tensile_strength = strength;
  SpaceFromParams(start, &c.space);
  CalibrationRunOptions co;
  co.quiet = true;
  co.report = false;
  co.cache_dir = cache;
  co.out_dir = (dir / "calibrate").string();
  const CalibrationSummary cal =
      RunCalibration(c, lab, ParseTensileCsv(SeedTensileCsv(), "t.csv"), co);
  REQUIRE(cal.validation.size() == 2);
  const ModelParameters params = ReadParamsFile((dir / "calibrate" / "calibrated.toml").string());
  REQUIRE(params.clay.bond_tensile_strength == strength);

  DiagnosisJobOptions d = SmallFrictionDiagnosis(dir);
  d.cache_dir = cache;
  d.free = free;
  d.noise_seeds = {2, 3, 4};
  d.effects = {"membrane_restraint"};  // linearised: no run of its own
  d.max_effects = 0;
  d.report = false;
  d.reuse_journals = {(dir / "calibrate" / "journal.csv").string()};
  const DiagnosisSummary s = RunDiagnosis(lab, params, d);
  // Two tests on packings 1-4 are the calibration's; only the bond
  // strength's finite-difference step is run.
  CHECK(s.imported_runs == 8);
  // Served, not approximated: the same residuals as a diagnosis that runs them.
  DiagnosisJobOptions own = d;
  own.reuse_journals.clear();
  own.out_dir = (dir / "own").string();
  const DiagnosisSummary r = RunDiagnosis(lab, params, own);
  CHECK(r.imported_runs == 0);
  CHECK(r.dem_runs == s.dem_runs + 8);
  REQUIRE(r.before.size() == s.before.size());
  for (size_t t = 0; t < r.before.size(); ++t) CHECK(r.before[t].rmse_kpa == s.before[t].rmse_kpa);
}
