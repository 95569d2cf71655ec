// Reads a --params TOML file of micro-parameters: sections [clay], [geogrid],
// [interface] and [effects.NAME]; keys are the MicroParameterTable names; values are SI numbers or
// strings with units. Unknown sections or keys and out-of-range values are
// errors that name the file, the key and what to do.
#pragma once
#include <string>
#include <vector>

#include "calibrate/model_parameters.h"

namespace demcal {

ModelParameters ReadParamsFile(const std::string& path);
// Same, from TOML text (source names the origin in messages).
ModelParameters ParseParamsToml(const std::string& text, const std::string& source);
// The file that ReadParamsFile reads back to `params`.
std::string FormatParamsToml(const ModelParameters& params);

}  // namespace demcal
