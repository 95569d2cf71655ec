#include "boundary_fingerprint.h"

#include <algorithm>
#include <cmath>

#include "kernel/effects/membrane_restraint.h"
#include "kernel/effects/undrained_pore_pressure.h"

namespace demcal {

namespace {

// q of fit f at strain e (linear in its grid; clamped at the ends).
double SimAt(const TestFit& f, double e) {
  if (e <= f.grid.front()) return f.sim.front();
  if (e >= f.grid.back()) return f.sim.back();
  const size_t k = std::upper_bound(f.grid.begin(), f.grid.end(), e) - f.grid.begin();
  const double t = (e - f.grid[k - 1]) / (f.grid[k] - f.grid[k - 1]);
  return f.sim[k - 1] + t * (f.sim[k] - f.sim[k - 1]);
}

// Indices of the fits with `layers` layers, by increasing sigma3.
std::vector<size_t> ByPressure(const std::vector<TestFit>& fits, int layers) {
  std::vector<size_t> idx;
  for (size_t i = 0; i < fits.size(); ++i)
    if (fits[i].layers == layers) idx.push_back(i);
  std::sort(idx.begin(), idx.end(),
            [&](size_t a, size_t b) { return fits[a].sigma3_kpa < fits[b].sigma3_kpa; });
  return idx;
}

}  // namespace

bool HasLinearisedResponse(const std::string& effect) {
  return effect == "membrane_restraint" || effect == "undrained_pore_pressure";
}

std::vector<double> DeviatorSlopeOverConfinement(const std::vector<TestFit>& fits, size_t t) {
  const TestFit& f = fits.at(t);
  std::vector<size_t> same = ByPressure(fits, f.layers);
  // The slope at this test's own pressure: between its neighbours in sigma3
  // (itself included), or, when its layer count has one pressure only,
  // between the plain tests that bracket it best.
  const double s3 = f.sigma3_kpa;
  if (same.size() < 2) same = ByPressure(fits, 0);
  if (same.size() < 2) return {};
  const size_t n = same.size();
  size_t lo = 0, hi = 1;
  const auto own =
      std::find_if(same.begin(), same.end(), [&](size_t i) { return fits[i].sigma3_kpa == s3; });
  if (own != same.end()) {  // central between its neighbours, one-sided at the ends
    const size_t i = own - same.begin();
    lo = i == 0 ? 0 : i - 1;
    hi = std::min(i + 1, n - 1);
  } else {  // the plain pair that brackets s3 (or the nearest end pair)
    while (lo + 2 < n && fits[same[lo + 1]].sigma3_kpa <= s3) ++lo;
    hi = lo + 1;
  }
  const TestFit& a = fits[same[lo]];
  const TestFit& b = fits[same[hi]];
  const double ds = b.sigma3_kpa - a.sigma3_kpa;
  if (!(ds > 0)) return {};
  std::vector<double> slope;
  for (double e : f.grid) slope.push_back((SimAt(b, e) - SimAt(a, e)) / ds);
  return slope;
}

bool LinearisedBoundaryResponse(const std::string& effect, double step,
                                const std::vector<TestFit>& fits, std::vector<double>* out) {
  if (!HasLinearisedResponse(effect)) return false;
  std::vector<double> r;
  for (size_t t = 0; t < fits.size(); ++t) {
    const TestFit& f = fits[t];
    if (f.sim_volumetric.size() != f.grid.size() || !(f.sim_radius_m > 0)) return false;
    const std::vector<double> slope = DeviatorSlopeOverConfinement(fits, t);
    if (slope.size() != f.grid.size()) return false;
    for (size_t k = 0; k < f.grid.size(); ++k) {
      const double ea = f.grid[k], ev = f.sim_volumetric[k];
      if (effect == "membrane_restraint") {
        // V = pi R^2 H: (R / R0)^2 = (1 - eps_v) / (1 - eps_a).
        const double r0 = f.sim_radius_m;
        const double radius = r0 * std::sqrt(std::max(0.0, 1 - ev) / std::max(1e-9, 1 - ea));
        const double sm = MembraneRadialStress(step, r0, radius) / 1e3;  // kPa
        r.push_back((slope[k] + 1) * sm);
      } else {
        const double u = PorePressureOfVolumeChange(step, ev) / 1e3;  // kPa
        r.push_back(-slope[k] * u);
      }
    }
  }
  *out = std::move(r);
  return true;
}

}  // namespace demcal
