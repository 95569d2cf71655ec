// How every runner (campaigns, calibrations, synthetic recordings) turns a
// params file and effects into the kernel's physics model and test options,
// so they cannot drift apart.
#pragma once
#include <vector>

#include "kernel/effects/effect.h"
#include "kernel/triaxial_protocol.h"
#include "runs/files/params_file.h"

namespace demcal {

inline PhysicsModel ModelFor(const ModelParameters& p, const std::vector<EffectRequest>& effects) {
  PhysicsModel model = ReinforcedModel(p.clay, p.geogrid, p.grid_soil_friction);
  ApplyEffects(effects, model);
  return model;
}

// The grid's geometry of this params file (rib width).
inline GeogridOptions GridFor(const ModelParameters& p) {
  GeogridOptions g;
  g.particle_radius = p.grid_rib_radius;
  return g;
}

// A curve-only test (no snapshots) of this material.
inline TriaxialOptions CurveTestOptions(const ModelParameters& p, double sigma3_kpa, double strain,
                                        int layers, int threads) {
  TriaxialOptions o;
  o.sigma3 = sigma3_kpa * 1e3;
  o.axial_strain = strain;
  o.layers = layers;
  o.density = p.clay.density;
  o.grid_density = p.geogrid.density;
  o.grid = GridFor(p);
  o.snapshot_strains = {};
  o.system.threads = threads;
  return o;
}

}  // namespace demcal
