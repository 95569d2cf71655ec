#include "lab_files.h"

#include <fstream>
#include <sstream>
#include <stdexcept>

namespace demcal {

std::string ReadTextFile(const std::string& path, const std::string& what) {
  std::ifstream in(path);
  if (!in) throw std::invalid_argument("cannot open " + what + " '" + path + "'");
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

LabData LoadLabData(const std::string& path) {
  if (path.empty()) return ParseLabCsv(SeedLabCsv(), "embedded seed data");
  return ParseLabCsv(ReadTextFile(path, "lab file"), path);
}

TensileTarget LoadTensileTarget(const std::string& path) {
  if (path.empty()) return ParseTensileCsv(SeedTensileCsv(), "embedded PET50-50 target");
  return ParseTensileCsv(ReadTextFile(path, "tensile target file"), path);
}

}  // namespace demcal
