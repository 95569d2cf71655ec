// One triaxial run as the kernel takes it, built once from the model's
// parameters and passed down: the packing to load or make, the physics, the
// test's options. Every runner (calibrations, diagnoses, synthetic
// recordings, campaigns) builds it here, so they cannot drift apart, and
// nothing below rederives it.
#pragma once
#include <cstdint>
#include <string>
#include <vector>

#include "calibrate/model_parameters.h"
#include "kernel/effects/effect.h"
#include "kernel/specimen.h"
#include "kernel/triaxial_protocol.h"

namespace demcal {

// The physics of these parameters with `effects` applied (throws for an
// unknown effect or a value out of its bounds).
PhysicsModel ModelFor(const ModelParameters& p, const std::vector<EffectRequest>& effects);

// The grid's geometry of these parameters (rib width).
GeogridOptions GridFor(const ModelParameters& p);

struct TriaxialRun {
  PackingOptions packing;
  PhysicsModel model;
  TriaxialOptions test;
  // Threads of the packing (if it must be made) and of the test; results
  // do not depend on them.
  void SetThreads(int threads) {
    packing.threads = threads;
    test.system.threads = threads;
  }
};

// A curve-only run (no snapshots) of `params` with `effects` on the packing
// of `packing_clay` (porosity and density) at `scale` and `seed`.
struct CurveRunSpec {
  double sigma3_kpa = 100, strain = 0.15;
  int layers = 0;
  double scale = 3;
  uint64_t seed = 1;
  int threads = 1;
};
TriaxialRun CurveRunFor(const ModelParameters& params, const std::vector<EffectRequest>& effects,
                        const MicroParameters& packing_clay, const CurveRunSpec& spec);

// Loads or makes the run's packing (cache_dir), then runs the test.
TriaxialResult RunTriaxial(const TriaxialRun& run, const std::string& cache_dir,
                           const ProgressFn& progress = {});

}  // namespace demcal
