#include "curve_objective.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

#include "objectives/curve_metrics.h"

namespace demcal {

double Interpolate(const std::vector<double>& x, const std::vector<double>& y, double xq) {
  if (x.size() < 2 || y.size() != x.size())
    throw std::invalid_argument("interpolation needs two or more points");
  if (xq < x.front() - 1e-12 || xq > x.back() + 1e-12)
    throw std::invalid_argument("strain " + std::to_string(xq) + " is outside the curve [" +
                                std::to_string(x.front()) + ", " + std::to_string(x.back()) + "]");
  const auto it = std::upper_bound(x.begin(), x.end(), xq);
  size_t k = std::min<size_t>(std::max<ptrdiff_t>(1, it - x.begin()), x.size() - 1);
  const double t = (xq - x[k - 1]) / (x[k] - x[k - 1]);
  return y[k - 1] + t * (y[k] - y[k - 1]);
}

size_t ResidualsPerTest(const TriaxialRecord& t, const ObjectiveOptions& o) {
  const auto n = static_cast<size_t>(o.grid_points);
  return n + 2 + (t.volumetric_strain.empty() ? 0 : n);
}

ObjectiveResult CompareCurves(const LabData& lab, const std::vector<SimulatedCurve>& sims,
                              const ObjectiveOptions& o) {
  if (o.grid_points < 2) throw std::invalid_argument("grid_points must be at least 2");
  ObjectiveResult res;
  for (const TriaxialRecord& rec : lab.tests) {
    const SimulatedCurve* sim = nullptr;
    for (const auto& s : sims)
      if (std::fabs(s.sigma3_kpa - rec.sigma3_kpa) < 1e-9 && s.layers == rec.layers) sim = &s;
    if (!sim)
      throw std::invalid_argument("the recorded test sigma3 = " + std::to_string(rec.sigma3_kpa) +
                                  " kPa, layers = " + std::to_string(rec.layers) + " (" +
                                  lab.source + ":" + std::to_string(rec.first_line) +
                                  ") has no simulated counterpart; run it or drop it");
    TestFit f;
    f.sigma3_kpa = rec.sigma3_kpa;
    f.layers = rec.layers;
    const double e0 = std::max(rec.axial_strain.front(), sim->axial_strain.front());
    const double e1 = std::min(rec.axial_strain.back(), sim->axial_strain.back());
    if (!(e1 > e0))
      throw std::invalid_argument("the simulated and recorded strain ranges of the test sigma3 = " +
                                  std::to_string(rec.sigma3_kpa) + " kPa do not overlap");
    double sum2 = 0;
    for (int g = 0; g < o.grid_points; ++g) {
      const double e = e0 + (e1 - e0) * g / (o.grid_points - 1);
      f.grid.push_back(e);
      f.lab.push_back(Interpolate(rec.axial_strain, rec.deviator_stress_kpa, e));
      f.sim.push_back(Interpolate(sim->axial_strain, sim->deviator_stress_kpa, e));
      if (sim->volumetric_strain.size() == sim->axial_strain.size())
        f.sim_volumetric.push_back(Interpolate(sim->axial_strain, sim->volumetric_strain, e));
      if (!rec.volumetric_strain.empty())
        f.lab_volumetric.push_back(Interpolate(rec.axial_strain, rec.volumetric_strain, e));
      sum2 += (f.sim.back() - f.lab.back()) * (f.sim.back() - f.lab.back());
    }
    if (!f.lab_volumetric.empty() && f.sim_volumetric.empty())
      throw std::invalid_argument(
          "the recorded test sigma3 = " + std::to_string(rec.sigma3_kpa) + " kPa, layers = " +
          std::to_string(rec.layers) + " (" + lab.source + ":" + std::to_string(rec.first_line) +
          ") has a volume change but its simulation recorded none; rerun it (runs of an "
          "older journal may lack it) or hold the volume change out (--hold-out volumetric)");
    f.sim_radius_m = sim->radius_m;
    const CurveMetrics ml = ComputeCurveMetrics(rec.axial_strain, rec.deviator_stress_kpa);
    const CurveMetrics ms = ComputeCurveMetrics(sim->axial_strain, sim->deviator_stress_kpa);
    f.rmse_kpa = std::sqrt(sum2 / o.grid_points);
    f.peak_lab_kpa = ml.peak;
    f.peak_sim_kpa = ms.peak;
    f.rmse_relative = ml.peak > 0 ? f.rmse_kpa / ml.peak : NAN;
    f.peak_error_kpa = ms.peak - ml.peak;
    f.e50_lab_kpa = ml.e50;
    f.e50_sim_kpa = ms.e50;
    f.e50_relative_error = ml.e50 > 0 ? (ms.e50 - ml.e50) / ml.e50 : 0;
    double tw = 1;
    const auto w = o.test_weights.find({rec.sigma3_kpa, rec.layers});
    if (w != o.test_weights.end()) tw = w->second;
    const double scale = o.noise_kpa > 0 ? o.noise_kpa : (ml.peak > 0 ? ml.peak : 1.0);
    const double wc = tw * o.weights.curve / std::sqrt(static_cast<double>(o.grid_points));
    for (int g = 0; g < o.grid_points; ++g)
      res.residuals.push_back(wc * (f.sim[g] - f.lab[g]) / scale);
    res.residuals.push_back(tw * o.weights.peak * f.peak_error_kpa / scale);
    res.residuals.push_back(tw * o.weights.e50 * f.e50_relative_error);
    if (!f.lab_volumetric.empty()) {
      double largest = 0, sv2 = 0;
      for (int g = 0; g < o.grid_points; ++g) {
        largest = std::max(largest, std::fabs(f.lab_volumetric[g]));
        sv2 += (f.sim_volumetric[g] - f.lab_volumetric[g]) *
               (f.sim_volumetric[g] - f.lab_volumetric[g]);
      }
      const double vscale =
          o.noise_volumetric > 0 ? o.noise_volumetric : std::max(largest, kVolumetricScaleFloor);
      f.rmse_volumetric = std::sqrt(sv2 / o.grid_points);
      f.rmse_volumetric_relative = f.rmse_volumetric / std::max(largest, kVolumetricScaleFloor);
      const double wv = tw * o.weights.volumetric / std::sqrt(static_cast<double>(o.grid_points));
      for (int g = 0; g < o.grid_points; ++g)
        res.residuals.push_back(wv * (f.sim_volumetric[g] - f.lab_volumetric[g]) / vscale);
    }
    res.tests.push_back(f);
  }
  for (double r : res.residuals) res.value += r * r;
  return res;
}

void AddTensileTerms(const TensileTarget& target, const TensileOutcome& sim,
                     const ObjectiveWeights& w, ObjectiveResult* res) {
  const double rt = w.tension * (sim.ultimate_tension_kn_per_m - target.ultimate_tension_kn_per_m) /
                    target.ultimate_tension_kn_per_m;
  const double re = w.elongation * (sim.strain_at_ultimate - target.strain_at_ultimate) /
                    target.strain_at_ultimate;
  res->residuals.push_back(rt);
  res->residuals.push_back(re);
  res->value += rt * rt + re * re;
}

}  // namespace demcal
