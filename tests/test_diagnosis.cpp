// The diagnosis's statistics against known answers (linear models with
// known noise), and the diagnosis pipeline on a small concealed effect.
#include <catch2/catch.hpp>
#include <cmath>
#include <random>

#include "calibrate/omitted_effect_test.h"

using namespace demcal;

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
  const OmittedEffectTest t = TestOmittedEffect(r, c.Jp, c.je, noise, white);
  CHECK(t.identifiable);
  CHECK(t.p_value < 1e-3);
  CHECK(t.strength == Approx(theta).margin(3 * t.strength_se));
  CHECK(t.strength_se < 0.5);
  CHECK(t.explained_fraction > 0.2);
  // A different shape explains less.
  const OmittedEffectTest o = TestOmittedEffect(r, c.Jp, c.je_other, noise, white);
  CHECK(o.statistic < t.statistic);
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
    if (TestOmittedEffect(r, c.Jp, c.je, noise, white).p_value < 0.05) ++rejected;
  }
  // F(1, 4) with the smooth variance estimated along the fingerprint and the
  // white part known: close to the nominal 5% (slightly below, as part of
  // the variance is known exactly rather than estimated).
  const double rate = rejected / static_cast<double>(reps);
  CHECK(rate > 0.02);
  CHECK(rate < 0.07);
}

TEST_CASE(
    "omitted-effect score test: a fingerprint the free parameters reproduce is not identifiable",
    "[diagnosis]") {
  LinearCase c;
  const Eigen::VectorXd je = 2.0 * c.Jp.col(0) - c.Jp.col(1);
  const Eigen::VectorXd r = c.Noise();
  const OmittedEffectTest t = TestOmittedEffect(r, c.Jp, je, {c.Noise(), c.Noise()}, {});
  CHECK_FALSE(t.identifiable);
  CHECK(t.statistic == 0);
  // M r is orthogonal to the columns of Jp.
  const Eigen::VectorXd m = ProjectOut(c.Jp, r);
  CHECK(std::fabs(c.Jp.col(0).dot(m)) < 1e-10);
  CHECK(std::fabs(c.Jp.col(1).dot(m)) < 1e-10);
  CHECK_THROWS_AS(TestOmittedEffect(r, c.Jp, je, {}, {}), std::invalid_argument);
}

TEST_CASE("BIC and the F tail against closed forms", "[diagnosis]") {
  CHECK(GaussianBic(10.0, 10, 2) == Approx(10 * std::log(1.0) + 2 * std::log(10.0)));
  // F(1, d2) tail at t^2 is the two-sided Student-t tail: d2 = 1 -> Cauchy.
  CHECK(FUpperTail(1.0, 1, 1) == Approx(0.5).epsilon(1e-9));
  CHECK(FUpperTail(0.0, 1, 3) == 1.0);
}
