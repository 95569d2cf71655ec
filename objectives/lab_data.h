// Laboratory recordings that the calibration compares against: triaxial
// curves in a tidy CSV format, and geogrid tensile targets.
//
// Triaxial CSV: '#' lines carry metadata ("# key: value"); the first other
// line is the header. Required columns: sigma3_kPa, layers, axial_strain,
// deviator_stress_kPa; optional: volumetric_strain, pore_pressure_kPa. One
// row per recorded point; the rows of one test (same sigma3_kPa and layers)
// are contiguous, strain increasing, as fractions (0.15 = 15%).
//
// Tensile CSV: header ultimate_tension_kN_per_m,strain_at_ultimate and one
// row (a fraction, 0.13 = 13%).
//
// ParseLabCsv (objectives/lab_import.h) reads this format and the exports of
// real rigs and other codes.
#pragma once
#include <map>
#include <string>
#include <vector>

namespace demcal {

struct TriaxialRecord {
  double sigma3_kpa = 0;
  int layers = 0;
  std::vector<double> axial_strain;         // fraction
  std::vector<double> deviator_stress_kpa;  // q
  std::vector<double> volumetric_strain;    // empty when not recorded
  std::vector<double> pore_pressure_kpa;    // empty when not recorded
  int first_line = 0;                       // where the test starts in its file
  std::string source;                       // its file
};

struct LabData {
  std::map<std::string, std::string> metadata;  // from '# key: value' lines
  std::vector<TriaxialRecord> tests;
  std::string source;
  // What the import changed or assumed, one line each ("FILE: ...").
  std::vector<std::string> warnings;

  // The test at (sigma3, layers), or nullptr.
  const TriaxialRecord* Find(double sigma3_kpa, int layers) const;
};

struct TensileTarget {
  double ultimate_tension_kn_per_m = 0;
  double strain_at_ultimate = 0;  // fraction
};

// Parse a tensile target's CSV text; `source` names it in errors
// ("FILE:LINE: problem; what to do"). Throws std::invalid_argument.
TensileTarget ParseTensileCsv(const std::string& text, const std::string& source);

// The embedded default: the seed study's 12 curves and its geogrid target.
const std::string& SeedLabCsv();
const std::string& SeedTensileCsv();

}  // namespace demcal
