// `demcal micro`: the seed study's particle-scale analysis (its Section
// 3.3-3.4) from demcal's own runs: measuring-sphere porosity and coordination
// number, contact-force chains, displacement fields, VTK snapshots, and a
// table that sets the findings against the study's claims.
#pragma once
#include <string>
#include <vector>

#include "runs/files/params_file.h"

namespace demcal {

struct MicroOptions {
  std::string out_dir = "results/micro";
  double scale = 1.0;  // the study's full scale by default
  uint64_t seed = 1;
  int threads = 0;
  std::string cache_dir;
  bool quiet = false;
  // Keep each case whose DIR/CASE/run.h5 was written with these parameters
  // and settings (a case is done once its run.h5 is in place; it is written
  // last, under another name, then renamed), and run only the others. A case
  // run with other settings is an error that names it.
  bool resume = false;
  double snapshot_strain = 0.15;
  // The loading protocol, as the calibration's target-scale runs load
  // (CalibrationConfig::full_scale_loading_ramp, its inertial number), so
  // that `micro --params calibrated.toml` runs the specimen the bridge
  // fitted: the platens start from rest over this strain (0 = abruptly,
  // a stress wave through a scale-1 specimen; performance.md).
  double loading_ramp_strain = 0.002;
  double inertial_number = 8e-4;
  // Measuring spheres: centre heights as fractions of the specimen height
  // (numbered top to bottom) and diameter; default the study's Figure 12.
  std::vector<double> sphere_heights = {7.0 / 8, 5.0 / 8, 3.0 / 8, 1.0 / 8};
  double sphere_diameter = 24e-3;  // [m]
  // Cases: (sigma3 kPa, layers). Default: 0-3 layers at 100 kPa, and plain
  // and 3 layers at 50 and 200 kPa.
  std::vector<std::pair<double, int>> cases;
};

struct MicroSummary {
  int cases_run = 0;
  int cases_resumed = 0;  // read back from their run.h5 (options.resume)
};

// Runs the cases and writes DIR/report.md and everything it shows.
MicroSummary RunMicroStudy(const ModelParameters& params, MicroOptions options);

}  // namespace demcal
