// The specimen options of `triaxial` and `bench`, and the run they share.
#pragma once
#include <CLI/CLI.hpp>
#include <cstdint>
#include <string>
#include <vector>

#include "calibrate/model_parameters.h"
#include "kernel/physics_model.h"
#include "kernel/specimen.h"
#include "kernel/triaxial_protocol.h"
#include "runs/executor/packing_cache.h"

namespace demcal {

// Options shared by every subcommand that builds a triaxial specimen.
struct SpecimenArgs {
  double sigma3_kpa = 100;
  double scale = 1.5;
  double strain = 0.15;
  double rate = 0;
  double inertial = 8e-4;
  double ramp = 0;
  std::string params;
  std::vector<std::string> effects;
  uint64_t seed = 1;
  int threads = 0;
  double mass_scale = 1;
  double timestep = 0;
  double safety = 0.8;
  double max_particle_steps = TriaxialOptions{}.max_particle_steps;
  double seating_kpa = 10;
  double diameter_mm = 61.8, height_mm = 125, rmin_mm = 0.4, rmax_mm = 1.8;
  std::string cache = DefaultCacheDir();
  std::vector<double> snapshots = {0.15};
  bool quiet = false;
  bool no_plots = false;
  bool energy = false;  // book the loading stage's energy balance
  int layers = 0;
  bool no_grid_mass_scaling = false;

  // Registers the options (full: also --no-plots and --snapshot-strains).
  void Add(CLI::App* app, bool full);
  // The --params file, or the defaults.
  ModelParameters Params() const;
  int Threads() const;
  // The packing of these options for this clay.
  PackingOptions Packing(const MicroParameters& clay) const;
  // The test's options (snapshots clipped to --strain).
  TriaxialOptions Triaxial(const MicroParameters& clay) const;
  // The physics: the params and their effects, then every --effect.
  PhysicsModel Model(const ModelParameters& p) const;
};

// Packs (or loads) the specimen and runs the test; record_points: curve
// points over the loading (the bench records few, so it times the time step
// rather than the recording).
TriaxialResult RunSpecimen(const SpecimenArgs& a, const ModelParameters& params, double* pack_time,
                           bool* cached, int record_points = 300);

}  // namespace demcal
