#include "duncan_chang.h"

#include <algorithm>
#include <cmath>
#include <set>
#include <sstream>
#include <stdexcept>
#include <string>

namespace demcal {

namespace {
std::string FormatNumber(double v) {
  std::ostringstream s;
  s << v;
  return s.str();
}
}  // namespace

LinearFit FitLine(const std::vector<double>& x, const std::vector<double>& y) {
  const size_t n = x.size();
  if (n < 2 || y.size() != n) throw std::invalid_argument("a line fit needs two or more points");
  double mx = 0, my = 0;
  for (size_t i = 0; i < n; ++i) {
    mx += x[i];
    my += y[i];
  }
  mx /= n;
  my /= n;
  double sxx = 0, sxy = 0, syy = 0;
  for (size_t i = 0; i < n; ++i) {
    sxx += (x[i] - mx) * (x[i] - mx);
    sxy += (x[i] - mx) * (y[i] - my);
    syy += (y[i] - my) * (y[i] - my);
  }
  if (sxx == 0) throw std::invalid_argument("a line fit needs two distinct x values");
  LinearFit f;
  f.slope = sxy / sxx;
  f.intercept = my - f.slope * mx;
  f.r2 = syy > 0 ? (sxy * sxy) / (sxx * syy) : 1.0;
  return f;
}

std::vector<DuncanChangFit> FitDuncanChang(const LabData& lab, double pa,
                                           std::vector<std::string>* skipped) {
  auto skip = [&](const std::string& why) {
    if (!skipped) throw std::invalid_argument(why);
    skipped->push_back(why);
  };
  auto name = [](const TriaxialRecord& t) {
    return "the test at sigma3 = " + FormatNumber(t.sigma3_kpa) + " kPa, " +
           std::to_string(t.layers) + " layers";
  };
  std::set<int> layer_set;
  for (const auto& t : lab.tests) layer_set.insert(t.layers);
  std::vector<DuncanChangFit> out;
  for (int layers : layer_set) {
    DuncanChangFit fit;
    fit.layers = layers;
    for (const auto& t : lab.tests) {
      if (t.layers != layers) continue;
      std::vector<double> e, r;
      for (size_t i = 0; i < t.axial_strain.size(); ++i)
        if (t.deviator_stress_kpa[i] > 0 && t.axial_strain[i] > 0) {
          const double ep = 100.0 * t.axial_strain[i];
          e.push_back(ep);
          r.push_back(ep / t.deviator_stress_kpa[i]);
        }
      if (e.size() < 2 || e.front() == e.back()) {
        skip("Duncan-Chang: " + name(t) + " has too few points with q > 0 for a fit");
        continue;
      }
      const LinearFit lf = FitLine(e, r);
      DuncanChangTest dt;
      dt.sigma3_kpa = t.sigma3_kpa;
      dt.a = lf.intercept;
      dt.b = lf.slope;
      dt.r2 = lf.r2;
      dt.ei = 1.0 / dt.a;
      dt.qf = *std::max_element(t.deviator_stress_kpa.begin(), t.deviator_stress_kpa.end());
      dt.rf = dt.b * dt.qf;
      fit.tests.push_back(dt);
    }
    if (fit.tests.empty()) continue;
    std::sort(fit.tests.begin(), fit.tests.end(),
              [](const DuncanChangTest& x, const DuncanChangTest& y) {
                return x.sigma3_kpa < y.sigma3_kpa;
              });
    const DuncanChangTest* ref = &fit.tests[0];
    for (const auto& t : fit.tests)
      if (std::fabs(t.sigma3_kpa - 100) < std::fabs(ref->sigma3_kpa - 100)) ref = &t;
    fit.a = ref->a;
    fit.b = ref->b;
    for (const auto& t : fit.tests) fit.rf += t.rf / fit.tests.size();
    std::vector<double> lx, ly;
    for (const auto& t : fit.tests) {
      if (t.ei <= 0) {
        skip("Duncan-Chang K, n: E_i <= 0 in the test at sigma3 = " + FormatNumber(t.sigma3_kpa) +
             " kPa, " + std::to_string(layers) +
             " layers (its e/q line has a negative intercept); left out of the K, n fit");
        continue;
      }
      lx.push_back(std::log10(t.sigma3_kpa / pa));
      ly.push_back(std::log10(t.ei / pa));
    }
    if (lx.size() >= 2) {
      const LinearFit lf = FitLine(lx, ly);
      fit.k = std::pow(10.0, lf.intercept);
      fit.n = lf.slope;
      fit.r2 = lf.r2;
    } else {
      fit.k = NAN;
      fit.n = NAN;
      if (skipped)
        skipped->push_back("Duncan-Chang K, n of the " + std::to_string(layers) +
                           "-layer tests: need two or more confining pressures, the data have " +
                           std::to_string(lx.size()));
    }
    out.push_back(fit);
  }
  return out;
}

double DuncanChangDeviator(double e, double sigma3, double k, double n, double rf, double qf,
                           double pa) {
  const double ei = k * pa * std::pow(sigma3 / pa, n);
  return e / (1.0 / ei + e * rf / qf);
}

}  // namespace demcal
