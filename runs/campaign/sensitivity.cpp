#include "sensitivity.h"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <stdexcept>

#include "kernel/specimen.h"  // SplitMix64

namespace demcal {

MorrisDesign MakeMorrisDesign(int d, int r, uint64_t seed, int p) {
  if (d < 1 || r < 2 || p < 2 || p % 2 != 0)
    throw std::invalid_argument("Morris needs >= 1 factor, >= 2 trajectories, an even level count");
  MorrisDesign m;
  m.factors = d;
  m.trajectories = r;
  m.levels = p;
  m.delta = p / (2.0 * (p - 1));
  SplitMix64 rng(seed);
  std::vector<int> order(d);
  for (int t = 0; t < r; ++t) {
    std::vector<double> x(d);
    // Base point on the grid such that x + delta or x - delta stays inside.
    for (int j = 0; j < d; ++j) {
      const int half = p / 2;
      const int k = static_cast<int>(rng.Next() % static_cast<uint64_t>(half));  // 0..p/2-1
      x[j] = static_cast<double>(k) / (p - 1);
      if (rng.Uniform() < 0.5) x[j] += m.delta;  // start high, step down
    }
    std::iota(order.begin(), order.end(), 0);
    for (int i = d - 1; i > 0; --i)
      std::swap(order[i], order[static_cast<int>(rng.Next() % static_cast<uint64_t>(i + 1))]);
    m.points.push_back(x);
    m.moved.push_back(-1);
    m.step.push_back(0);
    for (int j : order) {
      const double s = x[j] + m.delta <= 1.0 + 1e-12 ? m.delta : -m.delta;
      x[j] += s;
      m.points.push_back(x);
      m.moved.push_back(j);
      m.step.push_back(s);
    }
  }
  return m;
}

namespace {
// Elementary effects per factor, from the given trajectories.
std::vector<std::vector<double>> Effects(const MorrisDesign& m, const std::vector<double>& y,
                                         const std::vector<int>& trajectories) {
  std::vector<std::vector<double>> ee(m.factors);
  const size_t per = static_cast<size_t>(m.factors) + 1;
  for (int t : trajectories)
    for (size_t r = t * per + 1; r < (t + 1) * per; ++r)
      // A failed run (NaN) drops the two effects it takes part in, not the rest.
      if (std::isfinite(y[r]) && std::isfinite(y[r - 1]))
        ee[m.moved[r]].push_back((y[r] - y[r - 1]) / m.step[r]);
  return ee;
}

double MeanAbs(const std::vector<double>& e) {
  double s = 0;
  for (double v : e) s += std::fabs(v);
  return e.empty() ? NAN : s / e.size();
}

double Quantile(std::vector<double> v, double q) {
  std::sort(v.begin(), v.end());
  const double pos = q * (v.size() - 1);
  const size_t k = static_cast<size_t>(pos);
  const double t = pos - k;
  return k + 1 < v.size() ? v[k] * (1 - t) + v[k + 1] * t : v[k];
}
}  // namespace

std::vector<MorrisIndex> AnalyseMorris(const MorrisDesign& m, const std::vector<double>& y,
                                       int bootstrap, uint64_t seed) {
  if (y.size() != m.points.size())
    throw std::invalid_argument("Morris: one output per design point is needed");
  std::vector<int> all(m.trajectories);
  std::iota(all.begin(), all.end(), 0);
  const auto ee = Effects(m, y, all);
  std::vector<MorrisIndex> out(m.factors);
  for (int j = 0; j < m.factors; ++j) {
    const auto& e = ee[j];
    out[j].effects = static_cast<int>(e.size());
    if (e.empty()) {
      out[j].mu = out[j].mu_star = out[j].sigma = NAN;
      continue;
    }
    double s = 0;
    for (double v : e) s += v;
    out[j].mu = s / e.size();
    out[j].mu_star = MeanAbs(e);
    double var = 0;
    for (double v : e) var += (v - out[j].mu) * (v - out[j].mu);
    out[j].sigma = e.size() > 1 ? std::sqrt(var / (e.size() - 1)) : 0;
    out[j].mu_star_low = out[j].mu_star_high = out[j].mu_star;
  }
  if (bootstrap > 1) {
    SplitMix64 rng(seed);
    std::vector<std::vector<double>> samples(m.factors);
    std::vector<int> pick(m.trajectories);
    for (int b = 0; b < bootstrap; ++b) {
      for (int& t : pick) t = static_cast<int>(rng.Next() % static_cast<uint64_t>(m.trajectories));
      const auto eb = Effects(m, y, pick);
      for (int j = 0; j < m.factors; ++j)
        if (!eb[j].empty()) samples[j].push_back(MeanAbs(eb[j]));
    }
    for (int j = 0; j < m.factors; ++j)
      if (!samples[j].empty()) {
        out[j].mu_star_low = Quantile(samples[j], 0.025);
        out[j].mu_star_high = Quantile(samples[j], 0.975);
      }
  }
  return out;
}

SaltelliDesign MakeSaltelliDesign(int d, int n) {
  if (d < 1 || n < 2)
    throw std::invalid_argument("Sobol' indices need >= 1 factor and >= 2 samples");
  SaltelliDesign s;
  s.factors = d;
  s.base = n;
  // A and B from one 2d-dimensional Sobol' sequence, so they are independent.
  const UnitDesign ab = SobolSequence(n, 2 * d);
  for (int i = 0; i < n; ++i) s.points.emplace_back(ab[i].begin(), ab[i].begin() + d);
  for (int i = 0; i < n; ++i) s.points.emplace_back(ab[i].begin() + d, ab[i].end());
  for (int j = 0; j < d; ++j)
    for (int i = 0; i < n; ++i) {
      std::vector<double> x(ab[i].begin(), ab[i].begin() + d);
      x[j] = ab[i][d + j];
      s.points.push_back(x);
    }
  return s;
}

namespace {
void Estimate(const SaltelliDesign& s, const std::vector<double>& y, const std::vector<int>& rows,
              std::vector<double>* first, std::vector<double>* total) {
  const int n = s.base, d = s.factors;
  double mean = 0;
  for (int i : rows) mean += y[i] + y[n + i];
  mean /= 2.0 * rows.size();
  double var = 0;
  for (int i : rows) var += (y[i] - mean) * (y[i] - mean) + (y[n + i] - mean) * (y[n + i] - mean);
  var /= 2.0 * rows.size();
  first->assign(d, 0);
  total->assign(d, 0);
  for (int j = 0; j < d; ++j) {
    double f = 0, t = 0;
    for (int i : rows) {
      const double ya = y[i], yb = y[n + i], yab = y[(2 + j) * n + i];
      f += yb * (yab - ya);                // Saltelli 2010
      t += 0.5 * (ya - yab) * (ya - yab);  // Jansen 1999
    }
    (*first)[j] = var > 0 ? f / rows.size() / var : 0;
    (*total)[j] = var > 0 ? t / rows.size() / var : 0;
  }
}

}  // namespace

std::vector<SobolIndex> AnalyseSobol(const SaltelliDesign& s, const std::vector<double>& y,
                                     int bootstrap, uint64_t seed) {
  if (y.size() != s.points.size())
    throw std::invalid_argument("Sobol': one output per design point is needed");
  std::vector<int> rows(s.base);
  std::iota(rows.begin(), rows.end(), 0);
  std::vector<double> f, t;
  Estimate(s, y, rows, &f, &t);
  std::vector<SobolIndex> out(s.factors);
  for (int j = 0; j < s.factors; ++j) {
    out[j].first = f[j];
    out[j].total = t[j];
  }
  if (bootstrap > 1) {
    SplitMix64 rng(seed);
    std::vector<std::vector<double>> bf(s.factors), bt(s.factors);
    std::vector<int> pick(s.base);
    for (int b = 0; b < bootstrap; ++b) {
      for (int& i : pick) i = static_cast<int>(rng.Next() % static_cast<uint64_t>(s.base));
      Estimate(s, y, pick, &f, &t);
      for (int j = 0; j < s.factors; ++j) {
        bf[j].push_back(f[j]);
        bt[j].push_back(t[j]);
      }
    }
    for (int j = 0; j < s.factors; ++j) {
      out[j].first_low = Quantile(bf[j], 0.025);
      out[j].first_high = Quantile(bf[j], 0.975);
      out[j].total_low = Quantile(bt[j], 0.025);
      out[j].total_high = Quantile(bt[j], 0.975);
    }
  }
  return out;
}

}  // namespace demcal
