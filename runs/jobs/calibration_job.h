// `demcal calibrate` as a job: the calibration's stages
// (calibrate/calibration/calibration_stages.h) with every DEM run going
// through the executor and the calibration journal (runs/executor), and
// calibrated.toml, summary.json, history.csv and report.md (with figures)
// written after every stage, so a partial run is visible too.
#pragma once
#include <string>
#include <vector>

#include "calibrate/calibration/calibration_stages.h"
#include "objectives/lab_data.h"

namespace demcal {

struct CalibrationRunOptions {
  std::string out_dir = "results/calibrate";
  bool resume = false;
  bool retry_failed = false;        // with resume: rerun the journal's failed runs
  std::string cache_dir;            // packings; "" = DefaultCacheDir()
  int workers = 0;                  // 0 = all cores
  bool quiet = false;               // no progress lines
  bool report = true;               // figures and report.md
  std::vector<std::string> stages;  // empty = the configuration's list
  std::string data_identity;        // lab + tensile text: part of the journal hash
  // Other journals whose finished runs are served where they are this
  // calibration's (the same run, bit for bit: another configuration's
  // study on the same recordings).
  std::vector<std::string> reuse_journals;
};

// Resolves the drainage (ResolveDrainage), opens OUT/journal.csv keyed by
// the resolved configuration and the data, and calibrates.
CalibrationSummary RunCalibration(const CalibrationConfig& config, const LabData& lab,
                                  const TensileTarget& tensile,
                                  const CalibrationRunOptions& options);

}  // namespace demcal
