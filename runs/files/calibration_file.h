// Reads a calibration's TOML file (docs/calibration.md) over the defaults.
#pragma once
#include <string>

#include "calibrate/calibration/calibration_config.h"

namespace demcal {

// Defaults overridden by the TOML text. Unknown keys, stages or parameter
// names are errors naming the key and what is allowed.
CalibrationConfig ParseCalibrationToml(const std::string& text, const std::string& source);

}  // namespace demcal
