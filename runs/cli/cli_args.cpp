#include "cli_args.h"

#include <cmath>
#include <cstdio>
#include <sstream>
#include <stdexcept>

#include "objectives/lab_import.h"

namespace demcal {

std::vector<double> NumberList(const std::string& text, const std::string& what) {
  std::vector<double> out;
  std::stringstream ss(text);
  std::string item;
  while (std::getline(ss, item, ',')) {
    char* end = nullptr;
    const double v = std::strtod(item.c_str(), &end);
    if (item.empty() || *end != '\0')
      throw std::invalid_argument(what + ": '" + item + "' is not a number (give e.g. 50,100,200)");
    out.push_back(v);
  }
  return out;
}

std::vector<std::string> NameList(const std::string& text) {
  std::vector<std::string> out;
  std::stringstream ss(text);
  std::string item;
  while (std::getline(ss, item, ','))
    if (!item.empty()) out.push_back(item);
  return out;
}

std::vector<uint64_t> SeedList(const std::string& text, const std::string& what) {
  std::vector<uint64_t> out;
  for (double v : NumberList(text, what)) {
    if (!(v >= 0) || v != std::floor(v))
      throw std::invalid_argument(what + ": seeds are non-negative integers");
    out.push_back(static_cast<uint64_t>(v));
  }
  return out;
}

LabFiles LabArgs::Files() const {
  LabFiles f;
  f.paths = paths;
  if (!sigma3.empty()) f.sigma3_kpa = NumberList(sigma3, "--sigma3");
  if (!layers.empty())
    for (double v : NumberList(layers, "--layers")) {
      if (v != std::floor(v)) throw std::invalid_argument("--layers: whole numbers of layers");
      f.layers.push_back(static_cast<int>(v));
    }
  if (!columns.empty()) f.import.columns = ParseColumnMap(columns);
  f.import.negative_q_tolerance_kpa = q_tolerance;
  f.import.q_offset = q_offset == "subtract" ? QOffset::kSubtract : QOffset::kKeep;
  return f;
}

LabData LoadLab(const LabFiles& files, bool quiet) {
  LabData lab = LoadLabData(files);
  if (!quiet)
    for (const auto& w : lab.warnings) std::fprintf(stderr, "lab data: %s\n", w.c_str());
  return lab;
}

}  // namespace demcal
