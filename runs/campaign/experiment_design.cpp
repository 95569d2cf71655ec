#include "experiment_design.h"

#include <gsl/gsl_cdf.h>
#include <gsl/gsl_qrng.h>

#include <algorithm>
#include <cmath>
#include <numeric>
#include <sstream>
#include <stdexcept>

#include "kernel/specimen.h"  // SplitMix64

namespace demcal {

UnitDesign FullFactorial(const std::vector<int>& levels) {
  if (levels.empty()) throw std::invalid_argument("a factorial design needs at least one factor");
  size_t runs = 1;
  for (int l : levels) {
    if (l < 1) throw std::invalid_argument("each factor needs at least one level");
    runs *= static_cast<size_t>(l);
    if (runs > 10000000) throw std::invalid_argument("the factorial design has over 1e7 runs");
  }
  UnitDesign d(runs, std::vector<double>(levels.size()));
  for (size_t r = 0; r < runs; ++r) {
    size_t rest = r;
    // Last factor varies fastest.
    for (size_t j = levels.size(); j-- > 0;) {
      const int l = levels[j];
      const size_t k = rest % l;
      rest /= l;
      d[r][j] = l == 1 ? 0.5 : static_cast<double>(k) / (l - 1);
    }
  }
  return d;
}

double MinimumDistance(const UnitDesign& d) {
  double best = INFINITY;
  for (size_t a = 0; a < d.size(); ++a)
    for (size_t b = a + 1; b < d.size(); ++b) {
      double s = 0;
      for (size_t j = 0; j < d[a].size(); ++j) s += (d[a][j] - d[b][j]) * (d[a][j] - d[b][j]);
      best = std::min(best, std::sqrt(s));
    }
  return best;
}

UnitDesign LatinHypercube(int n, int d, uint64_t seed, int candidates) {
  if (n < 1 || d < 1) throw std::invalid_argument("a Latin hypercube needs n >= 1 and d >= 1");
  SplitMix64 rng(seed);
  UnitDesign best;
  double best_dist = -1;
  std::vector<int> perm(n);
  for (int c = 0; c < std::max(1, candidates); ++c) {
    UnitDesign x(n, std::vector<double>(d));
    for (int j = 0; j < d; ++j) {
      std::iota(perm.begin(), perm.end(), 0);
      for (int i = n - 1; i > 0; --i)  // Fisher-Yates with our own generator
        std::swap(perm[i], perm[static_cast<int>(rng.Next() % static_cast<uint64_t>(i + 1))]);
      for (int i = 0; i < n; ++i) x[i][j] = (perm[i] + rng.Uniform()) / n;
    }
    const double dist = n > 1 ? MinimumDistance(x) : 0.0;
    if (dist > best_dist) {
      best_dist = dist;
      best = std::move(x);
    }
  }
  return best;
}

UnitDesign SobolSequence(int n, int d) {
  if (n < 1 || d < 1 || d > 40)
    throw std::invalid_argument("a Sobol' design needs n >= 1 and 1 <= d <= 40");
  gsl_qrng* q = gsl_qrng_alloc(gsl_qrng_sobol, static_cast<unsigned>(d));
  UnitDesign x(n, std::vector<double>(d));
  std::vector<double> v(d);
  for (int i = 0; i < n; ++i) {
    gsl_qrng_get(q, v.data());
    x[i] = v;
  }
  gsl_qrng_free(q);
  return x;
}

bool ParameterRange::IsValid(std::string* error) const {
  std::ostringstream s;
  if (distribution == Distribution::kNormal) {
    if (!(b > 0)) s << name << ": a normal distribution needs a positive standard deviation";
  } else if (!(b > a)) {
    s << name << ": the upper bound " << b << " must exceed the lower bound " << a;
  } else if (distribution == Distribution::kLogUniform && !(a > 0)) {
    s << name << ": a log-uniform range needs positive bounds";
  }
  if (s.str().empty()) return true;
  if (error) *error = s.str();
  return false;
}

double ParameterRange::FromUnit(double u) const {
  switch (distribution) {
    case Distribution::kUniform:
      return a + (b - a) * u;
    case Distribution::kLogUniform:
      return a * std::pow(b / a, u);
    case Distribution::kNormal: {
      const double uu = std::clamp(u, 1e-12, 1 - 1e-12);
      return a + b * gsl_cdf_ugaussian_Pinv(uu);
    }
  }
  return NAN;
}

Distribution ParseDistribution(const std::string& name) {
  if (name == "uniform") return Distribution::kUniform;
  if (name == "log-uniform" || name == "loguniform") return Distribution::kLogUniform;
  if (name == "normal") return Distribution::kNormal;
  throw std::invalid_argument("unknown distribution '" + name +
                              "'; use uniform, log-uniform or normal");
}

}  // namespace demcal
