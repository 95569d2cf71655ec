#include "triaxial_setup.h"

#include "runs/executor/packing_cache.h"

namespace demcal {

PhysicsModel ModelFor(const ModelParameters& p, const std::vector<EffectRequest>& effects) {
  PhysicsModel model = ReinforcedModel(p.clay, p.geogrid, p.grid_soil_friction);
  ApplyEffects(effects, model);
  return model;
}

GeogridOptions GridFor(const ModelParameters& p) {
  GeogridOptions g;
  g.particle_radius = p.grid_rib_radius;
  return g;
}

TriaxialRun CurveRunFor(const ModelParameters& p, const std::vector<EffectRequest>& effects,
                        const MicroParameters& packing_clay, const CurveRunSpec& spec) {
  TriaxialRun run;
  run.packing = PackingOptionsFor(packing_clay, spec.scale, spec.seed, spec.threads);
  run.model = ModelFor(p, effects);
  TriaxialOptions& o = run.test;
  o.sigma3 = spec.sigma3_kpa * 1e3;
  o.axial_strain = spec.strain;
  o.layers = spec.layers;
  o.density = p.clay.density;
  o.grid_density = p.geogrid.density;
  o.grid = GridFor(p);
  o.snapshot_strains = {};
  o.system.threads = spec.threads;
  return run;
}

TriaxialResult RunTriaxial(const TriaxialRun& run, const std::string& cache_dir,
                           const ProgressFn& progress) {
  const Packing packing = LoadOrGeneratePacking(run.packing, cache_dir, {}, nullptr);
  return RunTriaxial(packing, run.model, run.test, progress);
}

}  // namespace demcal
