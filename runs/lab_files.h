// Reading lab files: a path, or the embedded seed data when the path is
// empty.
#pragma once
#include <string>

#include "objectives/lab_data.h"

namespace demcal {

std::string ReadTextFile(const std::string& path, const std::string& what);
LabData LoadLabData(const std::string& path);              // "" = embedded seed curves
TensileTarget LoadTensileTarget(const std::string& path);  // "" = embedded PET50-50

}  // namespace demcal
