#include "model_evaluator.h"

#include <algorithm>
#include <functional>
#include <queue>
#include <stdexcept>

namespace demcal {

double EstimatedWallTime(const std::vector<std::vector<double>>& batches, int workers) {
  if (workers < 1) throw std::invalid_argument("EstimatedWallTime: workers must be >= 1");
  double total = 0;
  for (std::vector<double> b : batches) {
    std::sort(b.begin(), b.end(), std::greater<double>());
    std::priority_queue<double, std::vector<double>, std::greater<double>> load;
    for (int w = 0; w < workers && w < static_cast<int>(b.size()); ++w) load.push(0.0);
    double end = 0;
    for (double t : b) {
      const double start = load.top();
      load.pop();
      load.push(start + t);
      end = std::max(end, start + t);
    }
    total += end;
  }
  return total;
}

std::vector<DemRequest> TestRequests(const LabData& tests, const std::vector<uint64_t>& seeds,
                                     const ModelParameters& params,
                                     const std::vector<EffectRequest>& effects,
                                     const TestRunSettings& settings) {
  std::vector<DemRequest> rq;
  for (const auto& t : tests.tests)
    for (uint64_t seed : seeds) {
      DemRequest r;
      r.kind = DemRunKind::kTriaxial;
      r.sigma3_kpa = t.sigma3_kpa;
      r.layers = t.layers;
      r.seed = seed;
      r.scale = settings.scale;
      r.strain = settings.strain;
      r.inertial_number = settings.inertial_number;
      r.params = params;
      r.effects = effects;
      r.packing_clay = settings.packing_clay;
      r.loading_ramp_strain = settings.loading_ramp_strain;
      rq.push_back(r);
    }
  return rq;
}

std::vector<SimulatedCurve> MeanCurves(const LabData& tests, const std::vector<DemResult>& runs,
                                       size_t seeds) {
  if (runs.size() != tests.tests.size() * seeds)
    throw std::logic_error("MeanCurves: runs do not match tests x seeds");
  std::vector<SimulatedCurve> sims;
  for (size_t i = 0; i < tests.tests.size(); ++i) {
    SimulatedCurve c;
    c.sigma3_kpa = tests.tests[i].sigma3_kpa;
    c.layers = tests.tests[i].layers;
    c.axial_strain = runs[i * seeds].strain;
    c.deviator_stress_kpa.assign(runs[i * seeds].value.size(), 0.0);
    for (size_t s = 0; s < seeds; ++s) {
      const DemResult& r = runs[i * seeds + s];
      if (r.value.size() != c.deviator_stress_kpa.size())
        throw std::logic_error("curves of one test have different strain points");
      for (size_t k = 0; k < r.value.size(); ++k) c.deviator_stress_kpa[k] += r.value[k] / seeds;
    }
    // Volumetric strain and radius only when every run has them.
    bool volumetric = true;
    for (size_t s = 0; s < seeds; ++s)
      volumetric = volumetric && runs[i * seeds + s].volumetric.size() == c.axial_strain.size();
    if (volumetric) {
      c.volumetric_strain.assign(c.axial_strain.size(), 0.0);
      for (size_t s = 0; s < seeds; ++s) {
        const DemResult& r = runs[i * seeds + s];
        for (size_t k = 0; k < r.volumetric.size(); ++k)
          c.volumetric_strain[k] += r.volumetric[k] / seeds;
        c.radius_m += r.radius_m / seeds;
      }
    }
    sims.push_back(c);
  }
  return sims;
}

std::string FirstRunError(std::vector<DemResult>::const_iterator first,
                          std::vector<DemResult>::const_iterator last) {
  for (auto it = first; it != last; ++it)
    if (!it->ok) return it->error.empty() ? std::string("a run failed") : it->error;
  return "";
}

}  // namespace demcal
