// Files of a calibration: calibrated.toml (a --params file), summary.json,
// history.csv, fits.csv, curves.csv and report.md with its figures.
#pragma once
#include <string>

#include "runs/jobs/calibration_job.h"

namespace demcal {

void WriteCalibrationOutputs(const CalibrationConfig& config, const LabData& lab,
                             const TensileTarget& tensile, const CalibrationSummary& summary,
                             const std::string& dir, bool report);

}  // namespace demcal
