// Files of a calibration: calibrated.toml (a --params file), summary.json,
// history.csv, fits.csv, curves.csv and report.md with its figures.
#pragma once
#include <nlohmann/json_fwd.hpp>
#include <string>
#include <vector>

#include "runs/jobs/calibration_job.h"

namespace demcal {

void WriteCalibrationOutputs(const CalibrationConfig& config, const LabData& lab,
                             const TensileTarget& tensile, const CalibrationSummary& summary,
                             const std::string& dir, bool report);

// The compensation flags (calibrate/parameter_space.h) as JSON, as
// summary.json and diagnosis.json give them.
nlohmann::json CompensationJson(const std::vector<CompensationFlag>& flags);

}  // namespace demcal
