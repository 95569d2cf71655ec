// Designs of experiments and global sensitivity against known answers.
#include <catch2/catch.hpp>
#include <cmath>
#include <set>

#include "runs/campaign/experiment_design.h"
#include "runs/campaign/sensitivity.h"

using namespace demcal;

TEST_CASE("full factorial enumerates every level combination", "[design]") {
  const UnitDesign d = FullFactorial({3, 2});
  REQUIRE(d.size() == 6);
  std::set<std::pair<double, double>> s;
  for (const auto& r : d) s.insert({r[0], r[1]});
  CHECK(s.size() == 6);
  CHECK(s.count({0.5, 1.0}) == 1);
  CHECK(FullFactorial({1})[0][0] == 0.5);
}

TEST_CASE("Latin hypercube: one point per stratum, maximin better than one draw", "[design]") {
  const int n = 20, dims = 4;
  const UnitDesign d = LatinHypercube(n, dims, 7, 50);
  for (int j = 0; j < dims; ++j) {
    std::set<int> strata;
    for (const auto& r : d) strata.insert(static_cast<int>(r[j] * n));
    CHECK(strata.size() == static_cast<size_t>(n));
  }
  CHECK(MinimumDistance(d) >= MinimumDistance(LatinHypercube(n, dims, 7, 1)));
  CHECK(LatinHypercube(n, dims, 7, 50) == d);  // deterministic
}

TEST_CASE("Sobol' sequence: known first points and low discrepancy", "[design]") {
  const UnitDesign s = SobolSequence(4, 2);
  CHECK(s[0][0] == 0.5);
  CHECK(s[0][1] == 0.5);
  CHECK(s[1][0] == 0.75);
  CHECK(s[1][1] == 0.25);
  // With the origin, the first 2^k points fill every interval of width 2^-k
  // on each axis once: the 63 points after the origin fill all but cell 0.
  const UnitDesign t = SobolSequence(63, 3);
  for (int j = 0; j < 3; ++j) {
    std::set<int> cells;
    for (const auto& r : t) cells.insert(static_cast<int>(r[j] * 64));
    CHECK(cells.size() == 63);
    CHECK(cells.count(0) == 0);
  }
}

TEST_CASE("parameter ranges map unit coordinates to values", "[design]") {
  ParameterRange u{"mu", Distribution::kUniform, 0.2, 0.6};
  CHECK(u.FromUnit(0.5) == Approx(0.4));
  ParameterRange l{"E", Distribution::kLogUniform, 1e6, 1e8};
  CHECK(l.FromUnit(0.5) == Approx(1e7));
  ParameterRange g{"c", Distribution::kNormal, 15e3, 2e3};
  CHECK(g.FromUnit(0.5) == Approx(15e3));
  CHECK(g.FromUnit(0.8413447) == Approx(17e3).epsilon(1e-5));
  CHECK_FALSE(ParameterRange{"x", Distribution::kLogUniform, -1, 1}.IsValid(nullptr));
  CHECK_THROWS(ParseDistribution("gamma"));
}

TEST_CASE("Sobol' indices of the Ishigami function match the analytic values within 0.02",
          "[sensitivity]") {
  const double a = 7, b = 0.1;
  const SaltelliDesign s = MakeSaltelliDesign(3, 8192);
  std::vector<double> y;
  for (const auto& u : s.points) {
    const double x1 = -M_PI + 2 * M_PI * u[0], x2 = -M_PI + 2 * M_PI * u[1],
                 x3 = -M_PI + 2 * M_PI * u[2];
    y.push_back(std::sin(x1) + a * std::sin(x2) * std::sin(x2) +
                b * std::pow(x3, 4) * std::sin(x1));
  }
  const auto idx = AnalyseSobol(s, y, 100);
  const double pi4 = std::pow(M_PI, 4), pi8 = std::pow(M_PI, 8);
  const double v = a * a / 8 + b * pi4 / 5 + b * b * pi8 / 18 + 0.5;
  const double v1 = 0.5 * std::pow(1 + b * pi4 / 5, 2), v2 = a * a / 8;
  const double v13 = b * b * pi8 * (1.0 / 18 - 1.0 / 50);
  const double s1 = v1 / v, s2 = v2 / v, s3 = 0.0;
  const double t1 = (v1 + v13) / v, t2 = v2 / v, t3 = v13 / v;
  CHECK(idx[0].first == Approx(s1).margin(0.02));
  CHECK(idx[1].first == Approx(s2).margin(0.02));
  CHECK(idx[2].first == Approx(s3).margin(0.02));
  CHECK(idx[0].total == Approx(t1).margin(0.02));
  CHECK(idx[1].total == Approx(t2).margin(0.02));
  CHECK(idx[2].total == Approx(t3).margin(0.02));
  for (const auto& i : idx) {  // the confidence intervals bracket the estimates
    CHECK(i.first_low <= i.first);
    CHECK(i.first <= i.first_high);
    CHECK(i.total_low <= i.total);
    CHECK(i.total <= i.total_high);
  }
}

TEST_CASE("Morris ranks the inputs of a known function", "[sensitivity]") {
  // y = 10 x1 + 4 x2^2 + 1 x3 + 0 x4 on the unit cube.
  const MorrisDesign m = MakeMorrisDesign(4, 20, 3);
  CHECK(m.points.size() == 20u * 5u);
  std::vector<double> y;
  for (const auto& x : m.points) y.push_back(10 * x[0] + 4 * x[1] * x[1] + x[2]);
  const auto idx = AnalyseMorris(m, y);
  CHECK(idx[0].mu_star == Approx(10));
  CHECK(idx[0].sigma == Approx(0).margin(1e-9));  // linear: every effect is the same
  CHECK(idx[2].mu_star == Approx(1));
  CHECK(idx[3].mu_star == 0.0);
  CHECK(idx[0].mu_star > idx[1].mu_star);
  CHECK(idx[1].mu_star > idx[2].mu_star);
  CHECK(idx[1].sigma > 0);  // non-linear: effects differ along the range
  for (const auto& x : m.points)
    for (double v : x) {
      CHECK(v >= -1e-12);
      CHECK(v <= 1 + 1e-12);
    }
  // A failed run drops only the two effects it takes part in.
  std::vector<double> holed = y;
  holed[7] = NAN;
  const auto h = AnalyseMorris(m, holed);
  int used = 0;
  for (const auto& i : h) used += i.effects;
  CHECK(used == 20 * 4 - 2);
  CHECK(h[0].mu_star == Approx(10));
  CHECK(h[3].mu_star == 0.0);
}
