#include "synthetic_lab.h"

#include <fmt/format.h>

#include <cmath>
#include <cstdio>
#include <random>
#include <stdexcept>

#include "objectives/curve_objective.h"
#include "runs/executor/dem_runner.h"
#include "runs/executor/packing_cache.h"
#include "runs/executor/run_pool.h"

namespace demcal {

SyntheticLab MakeSyntheticLab(const ModelParameters& truth, const SyntheticLabOptions& o) {
  if (o.seeds.empty()) throw std::invalid_argument("synthetic lab: give at least one seed");
  if (o.points < 2) throw std::invalid_argument("synthetic lab: points must be at least 2");
  std::vector<DemRequest> rq;
  for (double s3 : o.sigma3_kpa)
    for (int l : o.layers)
      for (uint64_t seed : o.seeds) {
        DemRequest r;
        r.sigma3_kpa = s3;
        r.layers = l;
        r.seed = seed;
        r.scale = o.scale;
        r.strain = o.strain;
        r.inertial_number = o.inertial_number;
        r.params = truth;
        r.packing_clay = o.packing_clay;
        r.effects = o.effects;
        rq.push_back(r);
      }
  DemRequest tensile;
  tensile.kind = DemRunKind::kTensile;
  tensile.params = truth;
  if (o.tensile) rq.push_back(tensile);
  const std::string cache = o.cache_dir.empty() ? DefaultCacheDir() : o.cache_dir;
  for (uint64_t seed : o.seeds)  // packings first, so workers never race to make one
    LoadOrGeneratePacking(PackingOptionsFor(o.packing_clay, o.scale, seed, PoolWorkers(0, 1, 64)),
                          cache, {}, nullptr);
  std::vector<DemResult> res(rq.size());
  size_t done = 0;
  RunPool(
      rq.size(), PoolWorkers(o.workers, 1, rq.size()),
      [&](size_t k) { res[k] = RunDemRequest(rq[k], cache, 1); },
      [&](size_t k) {
        if (!res[k].ok) throw std::runtime_error("synthetic lab: a run failed: " + res[k].error);
        if (!o.quiet) std::fprintf(stderr, "synthetic lab: %zu/%zu runs\n", ++done, rq.size());
      });
  std::mt19937_64 rng(o.noise_seed);
  std::normal_distribution<double> noise(0, 1);
  SyntheticLab out;
  out.csv = "# source: demcal synthetic-lab (known answers)\n# generated_by: demcal\n";
  out.csv += fmt::format("# scale: {:g}\n# seeds:", o.scale);
  for (auto s : o.seeds) out.csv += fmt::format(" {}", s);
  out.csv += fmt::format("\n# noise_kPa: {:g}\n", o.noise_kpa);
  for (const auto& e : o.effects) {
    out.csv += "# effect: " + e.name;
    for (const auto& [k, v] : e.values) out.csv += fmt::format(" {}={:g}", k, v);
    out.csv += "\n";
  }
  if (o.volumetric) out.csv += fmt::format("# noise_volumetric: {:g}\n", o.noise_volumetric);
  out.csv += o.volumetric ? "sigma3_kPa,layers,axial_strain,deviator_stress_kPa,volumetric_strain\n"
                          : "sigma3_kPa,layers,axial_strain,deviator_stress_kPa\n";
  const size_t ns = o.seeds.size();
  const size_t ntests = o.sigma3_kpa.size() * o.layers.size();
  for (size_t t = 0; t < ntests; ++t) {
    const DemRequest& r0 = rq[t * ns];
    for (int i = 0; i < o.points; ++i) {
      const double e = o.strain * i / (o.points - 1);
      double q = 0;
      for (size_t s = 0; s < ns; ++s) {
        const DemResult& r = res[t * ns + s];
        q += Interpolate(r.strain, r.value, std::min(e, r.strain.back())) / ns;
      }
      if (o.noise_kpa > 0 && i > 0) q += o.noise_kpa * noise(rng);
      // Recordings start at the origin after consolidation and q >= 0 (the
      // DEM's first point can sit a fraction of a kPa off the servo target).
      q = i == 0 ? 0.0 : std::max(0.0, q);
      out.csv += fmt::format("{:g},{},{:.6f},{:.6f}", r0.sigma3_kpa, r0.layers, e, q);
      if (o.volumetric) {
        double ev = 0;
        for (size_t s = 0; s < ns; ++s) {
          const DemResult& r = res[t * ns + s];
          if (r.volumetric.size() != r.strain.size())
            throw std::runtime_error("synthetic lab: a run has no volumetric strain");
          ev += Interpolate(r.strain, r.volumetric, std::min(e, r.strain.back())) / ns;
        }
        if (o.noise_volumetric > 0 && i > 0) ev += o.noise_volumetric * noise(rng);
        out.csv += fmt::format(",{:.8f}", i == 0 ? 0.0 : ev);
      }
      out.csv += "\n";
    }
  }
  if (!o.tensile) return out;
  const DemResult& g = res.back();
  out.tensile_csv = fmt::format(
      "# source: demcal synthetic-lab (known answers)\nultimate_tension_kN_per_m,"
      "strain_at_ultimate\n{:.6f},{:.6f}\n",
      g.peak, g.strain_at_peak);
  return out;
}

}  // namespace demcal
