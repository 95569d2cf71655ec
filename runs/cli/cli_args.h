// Options and lists shared by several subcommands: comma lists of numbers,
// names and seeds, and the lab-file options of calibrate, diagnose and
// analyze-lab (one reader for all three, objectives/lab_import.h).
#pragma once
#include <CLI/CLI.hpp>
#include <cstdint>
#include <string>
#include <vector>

#include "objectives/lab_data.h"
#include "runs/files/lab_files.h"

namespace demcal {

std::vector<double> NumberList(const std::string& text, const std::string& what);
std::vector<std::string> NameList(const std::string& text);
std::vector<uint64_t> SeedList(const std::string& text, const std::string& what);

struct LabArgs {
  std::vector<std::string> paths;
  std::string sigma3, layers, columns, q_offset = "keep";
  double q_tolerance = 0;

  void Add(CLI::App* app) {
    app->add_option("--lab", paths,
                    "lab CSV (repeatable: the files' tests are merged; default: the embedded "
                    "seed-study curves)");
    app->add_option("--sigma3", sigma3,
                    "confining pressure of --lab files without a sigma3_kPa column [kPa]: one "
                    "for all files, or a comma list, one per file");
    app->add_option("--layers", layers,
                    "geogrid layers of --lab files without a layers column (default 0): one, "
                    "or one per file");
    app->add_option("--columns", columns,
                    "map the file's headers: \"axial_strain=Axial strain (%),"
                    "deviator_stress_kPa=Deviator (kPa)\" (units from the header's brackets)");
    app->add_option("--q-tolerance", q_tolerance,
                    "q below zero read as a load-cell offset up to this much [kPa]; 0 = the "
                    "largest of 2% of the test's peak, 5% of sigma3 and 3 x its noise s.d.")
        ->capture_default_str();
    app->add_option("--q-offset", q_offset,
                    "keep: q as recorded; subtract: minus the first reading's q")
        ->check(CLI::IsMember({"keep", "subtract"}))
        ->capture_default_str();
  }

  LabFiles Files() const;
};
#if 0
  LabFiles Files() const {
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
};

#endif
// Loads the recordings and says on stderr what the import changed.
LabData LoadLab(const LabFiles& files, bool quiet);
#if 0
LabData LoadLab(const LabFiles& files, bool quiet) {
  LabData lab = LoadLabData(files);
  if (!quiet)
    for (const auto& w : lab.warnings) std::fprintf(stderr, "lab data: %s\n", w.c_str());
  return lab;
}

#endif

}  // namespace demcal
