// Recordings made by demcal itself ("known answers"): the triaxial tests of
// a parameter set on packing seeds the calibration does not use, written as
// a lab CSV (mean over the seeds, optional Gaussian noise), and the geogrid
// strip's tensile target. Used by the known-answer checks of the calibration
// and, with effects switched on, by the diagnosis self-test.
#pragma once
#include <cstdint>
#include <string>
#include <vector>

#include "kernel/effects/effect.h"
#include "runs/files/params_file.h"

namespace demcal {

struct SyntheticLabOptions {
  std::vector<double> sigma3_kpa = {50, 100, 200};
  std::vector<int> layers = {0, 1, 2, 3};
  std::vector<uint64_t> seeds = {101};
  double scale = 3, strain = 0.15, inertial_number = 8e-4;
  int points = 61;       // recorded points per test, 0 to strain
  double noise_kpa = 0;  // s.d. of Gaussian noise added to q
  // Also record the volumetric strain (compression positive), as a drained
  // test's volume gauge would, with Gaussian noise of this s.d. [-].
  bool volumetric = false;
  double noise_volumetric = 1e-4;
  uint64_t noise_seed = 1;
  std::vector<EffectRequest> effects;
  bool tensile = true;  // also the strip's tensile target
  // Packings from these clay parameters (as a calibration would make them).
  MicroParameters packing_clay;
  std::string cache_dir;
  int workers = 0;
  bool quiet = false;
};

struct SyntheticLab {
  std::string csv;          // lab CSV text (ParseLabCsv reads it)
  std::string tensile_csv;  // tensile target CSV text
};

SyntheticLab MakeSyntheticLab(const ModelParameters& truth, const SyntheticLabOptions& options);

}  // namespace demcal
