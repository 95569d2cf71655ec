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

// "50,100,200" -> numbers; `what` names the option in the error.
std::vector<double> NumberList(const std::string& text, const std::string& what);
// "a,b" -> names (empty items dropped).
std::vector<std::string> NameList(const std::string& text);
// Non-negative integers.
std::vector<uint64_t> SeedList(const std::string& text, const std::string& what);

// The lab-file options of calibrate, diagnose and analyze-lab.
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

// Loads the recordings and says on stderr what the import changed.
LabData LoadLab(const LabFiles& files, bool quiet);

}  // namespace demcal
