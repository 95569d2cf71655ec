// Opening result files for writing, with an error that names the file.
#pragma once
#include <cstdio>
#include <stdexcept>
#include <string>

namespace demcal {

inline std::FILE* OpenForWriting(const std::string& path) {
  std::FILE* f = std::fopen(path.c_str(), "w");
  if (!f) throw std::runtime_error("cannot write " + path + " (check the folder and free space)");
  return f;
}

}  // namespace demcal
