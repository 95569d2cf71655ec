// Scratch folders, file contents and shell commands for the tests that run
// the real program (campaign and calibration runners).
#pragma once
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

namespace demcal::testing {

// An empty folder under the system's temporary directory, its name unique to
// this process, so that tests run at once (ctest -j, two checkouts) do not
// share one.
inline std::filesystem::path Fresh(const std::string& name) {
  const std::filesystem::path p =
      std::filesystem::temp_directory_path() /
      ("demcal_test_" + name + "_" + std::to_string(static_cast<long>(::getpid())));
  std::filesystem::remove_all(p);
  std::filesystem::create_directories(p);
  return p;
}

inline std::string Slurp(const std::filesystem::path& p) {
  std::ifstream in(p);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

inline int Shell(const std::string& cmd) { return std::system(cmd.c_str()); }

}  // namespace demcal::testing
