#include "lab_data.h"

#include <cmath>
#include <cstdlib>
#include <set>
#include <sstream>
#include <stdexcept>

namespace demcal {

namespace {
[[noreturn]] void Fail(const std::string& source, int line, const std::string& what) {
  std::ostringstream s;
  s << source << ":" << line << ": " << what;
  throw std::invalid_argument(s.str());
}

std::string Trim(const std::string& s) {
  const size_t a = s.find_first_not_of(" \t\r");
  if (a == std::string::npos) return "";
  const size_t b = s.find_last_not_of(" \t\r");
  return s.substr(a, b - a + 1);
}

std::vector<std::string> SplitCsv(const std::string& line) {
  std::vector<std::string> out;
  std::stringstream ss(line);
  std::string cell;
  while (std::getline(ss, cell, ',')) out.push_back(Trim(cell));
  if (!line.empty() && line.back() == ',') out.push_back("");
  return out;
}

double Number(const std::string& cell, const std::string& column, const std::string& source,
              int line) {
  const char* b = cell.c_str();
  char* e = nullptr;
  const double v = std::strtod(b, &e);
  if (cell.empty() || e == b || *e != '\0' || !std::isfinite(v))
    Fail(source, line,
         "column '" + column + "' holds '" + cell +
             "', not a number; write plain decimal numbers (no units in cells)");
  return v;
}

// Reads '#' metadata, the header and the data rows.
struct Table {
  std::map<std::string, std::string> meta;
  std::vector<std::string> header;
  std::vector<std::vector<std::string>> rows;
  std::vector<int> lines;
};

Table ReadTable(const std::string& text, const std::string& source) {
  Table t;
  std::stringstream in(text);
  std::string line;
  int n = 0;
  while (std::getline(in, line)) {
    ++n;
    const std::string s = Trim(line);
    if (s.empty()) continue;
    if (s[0] == '#') {
      const size_t colon = s.find(':');
      if (colon != std::string::npos) {
        // Repeated keys (a multi-line rule) are joined line by line.
        std::string& v = t.meta[Trim(s.substr(1, colon - 1))];
        v += (v.empty() ? "" : "\n") + Trim(s.substr(colon + 1));
      }
      continue;
    }
    if (t.header.empty()) {
      t.header = SplitCsv(s);
      continue;
    }
    t.rows.push_back(SplitCsv(s));
    t.lines.push_back(n);
  }
  if (t.header.empty()) Fail(source, n, "no header line; the file is empty");
  return t;
}
}  // namespace

const TriaxialRecord* LabData::Find(double sigma3_kpa, int layers) const {
  for (const auto& t : tests)
    if (std::fabs(t.sigma3_kpa - sigma3_kpa) < 1e-9 && t.layers == layers) return &t;
  return nullptr;
}

LabData ParseLabCsv(const std::string& text, const std::string& source) {
  const Table t = ReadTable(text, source);
  static const std::vector<std::string> required = {"sigma3_kPa", "layers", "axial_strain",
                                                    "deviator_stress_kPa"};
  static const std::vector<std::string> optional = {"volumetric_strain", "pore_pressure_kPa"};
  std::map<std::string, size_t> col;
  for (size_t c = 0; c < t.header.size(); ++c) {
    const std::string& h = t.header[c];
    bool known = false;
    for (const auto& k : required) known = known || h == k;
    for (const auto& k : optional) known = known || h == k;
    if (!known)
      Fail(source, 0,
           "unknown column '" + h +
               "'; the columns are sigma3_kPa, layers, axial_strain, "
               "deviator_stress_kPa and optionally volumetric_strain, pore_pressure_kPa");
    if (col.count(h)) Fail(source, 0, "column '" + h + "' appears twice");
    col[h] = c;
  }
  for (const auto& k : required)
    if (!col.count(k)) Fail(source, 0, "missing column '" + k + "'");
  LabData lab;
  lab.metadata = t.meta;
  lab.source = source;
  std::set<std::pair<long long, int>> seen;
  for (size_t r = 0; r < t.rows.size(); ++r) {
    const auto& row = t.rows[r];
    const int ln = t.lines[r];
    if (row.size() != t.header.size())
      Fail(source, ln,
           "has " + std::to_string(row.size()) + " cells, the header has " +
               std::to_string(t.header.size()));
    auto get = [&](const std::string& k) { return Number(row[col.at(k)], k, source, ln); };
    const double s3 = get("sigma3_kPa");
    const double lay = get("layers");
    const double e = get("axial_strain");
    const double q = get("deviator_stress_kPa");
    if (s3 <= 0) Fail(source, ln, "sigma3_kPa must be positive (confining pressure in kPa)");
    if (lay < 0 || lay != std::floor(lay) || lay > 20)
      Fail(source, ln, "layers must be a whole number of geogrid layers (0 for plain soil)");
    if (e < 0) Fail(source, ln, "axial_strain is negative; strains are compression-positive");
    if (q < 0) Fail(source, ln, "deviator_stress_kPa is negative; triaxial compression has q >= 0");
    const int layers = static_cast<int>(lay);
    const bool new_test = lab.tests.empty() || std::fabs(lab.tests.back().sigma3_kpa - s3) > 1e-9 ||
                          lab.tests.back().layers != layers;
    if (new_test) {
      const auto key = std::make_pair(std::llround(s3 * 1e6), layers);
      if (seen.count(key))
        Fail(source, ln,
             "the test sigma3 = " + row[col.at("sigma3_kPa")] +
                 " kPa, layers = " + std::to_string(layers) +
                 " appears twice (duplicate test, or its rows are not contiguous); "
                 "keep each test's rows together, once");
      seen.insert(key);
      TriaxialRecord rec;
      rec.sigma3_kpa = s3;
      rec.layers = layers;
      rec.first_line = ln;
      lab.tests.push_back(rec);
    }
    TriaxialRecord& rec = lab.tests.back();
    if (!rec.axial_strain.empty() && e <= rec.axial_strain.back())
      Fail(source, ln,
           "axial_strain " + row[col.at("axial_strain")] +
               " does not increase within the test (previous " +
               std::to_string(rec.axial_strain.back()) + "); sort the rows by strain");
    rec.axial_strain.push_back(e);
    rec.deviator_stress_kpa.push_back(q);
    if (col.count("volumetric_strain")) rec.volumetric_strain.push_back(get("volumetric_strain"));
    if (col.count("pore_pressure_kPa")) rec.pore_pressure_kpa.push_back(get("pore_pressure_kPa"));
  }
  if (lab.tests.empty()) Fail(source, 1, "no data rows");
  for (const auto& rec : lab.tests) {
    if (rec.axial_strain.size() < 3)
      Fail(source, rec.first_line,
           "the test at sigma3 = " + std::to_string(rec.sigma3_kpa) +
               " kPa has fewer than 3 points");
    if (rec.axial_strain.back() > 1.0)
      Fail(source, rec.first_line,
           "axial_strain reaches " + std::to_string(rec.axial_strain.back()) +
               ", which looks like percent; give strains as fractions (15% = 0.15)");
  }
  return lab;
}

TensileTarget ParseTensileCsv(const std::string& text, const std::string& source) {
  const Table t = ReadTable(text, source);
  if (t.header.size() != 2 || t.header[0] != "ultimate_tension_kN_per_m" ||
      t.header[1] != "strain_at_ultimate")
    Fail(source, 0, "the header must be 'ultimate_tension_kN_per_m,strain_at_ultimate'");
  if (t.rows.size() != 1) Fail(source, 0, "a tensile target file holds exactly one data row");
  const auto& row = t.rows[0];
  if (row.size() != 2) Fail(source, t.lines[0], "needs two cells");
  TensileTarget g;
  g.ultimate_tension_kn_per_m = Number(row[0], t.header[0], source, t.lines[0]);
  g.strain_at_ultimate = Number(row[1], t.header[1], source, t.lines[0]);
  if (g.ultimate_tension_kn_per_m <= 0)
    Fail(source, t.lines[0], "ultimate_tension_kN_per_m must be positive");
  if (g.strain_at_ultimate <= 0) Fail(source, t.lines[0], "strain_at_ultimate must be positive");
  if (g.strain_at_ultimate > 1)
    Fail(source, t.lines[0],
         "strain_at_ultimate looks like percent; give it as a fraction (13% = 0.13)");
  return g;
}

}  // namespace demcal
