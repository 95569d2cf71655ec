#include "lab_files.h"

#include <fmt/format.h>

#include <fstream>
#include <sstream>
#include <stdexcept>

namespace demcal {

std::string ReadTextFile(const std::string& path, const std::string& what) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::invalid_argument("cannot open " + what + " '" + path + "'");
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

bool LabFiles::IsValid(std::string* error) const {
  std::string e;
  const size_t n = paths.size();
  if (n == 0 && (!sigma3_kpa.empty() || !layers.empty()))
    e = "--sigma3 and --layers describe --lab files; none is given (the embedded seed data "
        "has its columns)";
  else if (sigma3_kpa.size() > 1 && sigma3_kpa.size() != n)
    e = fmt::format(
        "--sigma3 gives {} values for {} --lab files: give one for all, or one per file",
        sigma3_kpa.size(), n);
  else if (layers.size() > 1 && layers.size() != n)
    e = fmt::format(
        "--layers gives {} values for {} --lab files: give one for all, or one per file",
        layers.size(), n);
  for (double s : sigma3_kpa)
    if (e.empty() && !(s > 0))
      e = fmt::format("--sigma3 {:g}: a confining pressure is positive (kPa)", s);
  for (int l : layers)
    if (e.empty() && (l < 0 || l > 20)) e = fmt::format("--layers {}: 0 to 20 geogrid layers", l);
  if (e.empty()) import.IsValid(&e);
  if (e.empty()) return true;
  if (error) *error = e;
  return false;
}

namespace {
LabImportOptions OptionsForFile(const LabFiles& f, size_t k) {
  LabImportOptions o = f.import;
  if (!f.sigma3_kpa.empty()) o.sigma3_kpa = f.sigma3_kpa[f.sigma3_kpa.size() == 1 ? 0 : k];
  if (!f.layers.empty()) o.layers = f.layers[f.layers.size() == 1 ? 0 : k];
  return o;
}

bool DefaultImport(const LabImportOptions& o) {
  const LabImportOptions d;
  return o.columns.empty() && o.sigma3_kpa == d.sigma3_kpa && o.layers == d.layers &&
         o.negative_q_tolerance_kpa == d.negative_q_tolerance_kpa && o.q_offset == d.q_offset;
}
}  // namespace

LabData LoadLabData(const LabFiles& f) {
  std::string err;
  if (!f.IsValid(&err)) throw std::invalid_argument(err);
  if (f.paths.empty()) return ParseLabCsv(SeedLabCsv(), "embedded seed data");
  LabData lab;
  for (size_t k = 0; k < f.paths.size(); ++k)
    MergeLabData(
        &lab, ParseLabCsv(ReadTextFile(f.paths[k], "lab file"), f.paths[k], OptionsForFile(f, k)));
  return lab;
}

LabData LoadLabData(const std::string& path) {
  LabFiles f;
  if (!path.empty()) f.paths = {path};
  return LoadLabData(f);
}

std::string LabDataIdentity(const LabFiles& f) {
  if (f.paths.empty()) return SeedLabCsv();
  if (f.paths.size() == 1 && DefaultImport(OptionsForFile(f, 0)))
    return ReadTextFile(f.paths[0], "lab file");
  std::string id;
  for (size_t k = 0; k < f.paths.size(); ++k) {
    const LabImportOptions o = OptionsForFile(f, k);
    id += fmt::format("# file {}: sigma3 {:g}, layers {}, q tolerance {:g}, q offset {}\n", k,
                      o.sigma3_kpa, o.layers, o.negative_q_tolerance_kpa,
                      o.q_offset == QOffset::kSubtract ? "subtract" : "keep");
    for (const auto& [a, b] : o.columns) id += "# column " + a + "=" + b + "\n";
    id += ReadTextFile(f.paths[k], "lab file") + "\n";
  }
  return id;
}

TensileTarget LoadTensileTarget(const std::string& path) {
  if (path.empty()) return ParseTensileCsv(SeedTensileCsv(), "embedded PET50-50 target");
  return ParseTensileCsv(ReadTextFile(path, "tensile target file"), path);
}

void WriteLabImportNotes(const LabData& lab, std::FILE* f) {
  if (lab.warnings.empty()) return;
  std::fprintf(f, "What the import of the recordings changed or assumed:\n\n");
  for (const auto& w : lab.warnings) std::fprintf(f, "- %s\n", w.c_str());
  std::fprintf(f, "\n");
}

}  // namespace demcal
