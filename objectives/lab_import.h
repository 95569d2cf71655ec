// Importing triaxial recordings as labs and other codes write them: the
// tidy format of lab_data.h, and the spreadsheet exports a lab engineer has
// (units in the headers, percent strain, extra columns, CRLF, ';' with
// decimal commas, a load cell zeroed with a small offset, repeated or
// unsorted strains, one test per file without a sigma3 column).
//
// Every change the import makes to what the file says is one line in
// LabData::warnings; what it cannot read safely is refused with the file,
// the line and the fix (std::invalid_argument). demcal reads back whatever
// it writes (demcal triaxial's curve.csv, demcal synthetic-lab's lab CSV).
#pragma once
#include <map>
#include <string>
#include <vector>

#include "objectives/lab_data.h"

namespace demcal {

enum class QOffset {
  kKeep,      // q as recorded (a small offset is harmless to a curve fit)
  kSubtract,  // q minus the first point's q (a load cell zeroed late)
};

struct LabImportOptions {
  // demcal column -> the file's header, e.g. {"axial_strain", "Axial strain
  // (%)"}. The unit is read from the header's "(unit)" or "[unit]": kPa,
  // Pa, MPa, psi for stresses, %, - for strains. Targets: sigma3_kPa,
  // layers, axial_strain, deviator_stress_kPa, volumetric_strain,
  // pore_pressure_kPa (the "_kPa" may be left out).
  std::map<std::string, std::string> columns;
  // For a file without a sigma3_kPa column (and no '# sigma3_kPa:' line):
  // its confining pressure [kPa]; 0 = not given.
  double sigma3_kpa = 0;
  // For a file without a layers column: its geogrid layers; -1 = not given
  // (then 0, with a warning).
  int layers = -1;
  // q below zero is read as an offset up to this much [kPa]; 0 = automatic:
  // the largest of 2% of the test's peak, 5% of its sigma3 (consolidation
  // within 1% of sigma3 on each boundary, then the platens' start) and 3
  // times its noise s.d.
  double negative_q_tolerance_kpa = 0;
  QOffset q_offset = QOffset::kKeep;

  bool IsValid(std::string* error) const;
};

// "axial_strain=Axial strain (%),deviator_stress_kPa=Deviator (kPa)" (the
// --columns option) -> the map above; throws std::invalid_argument.
std::map<std::string, std::string> ParseColumnMap(const std::string& text);

// Reads triaxial recordings; `source` names the file in errors and
// warnings ("FILE:LINE: problem; what to do").
LabData ParseLabCsv(const std::string& text, const std::string& source,
                    const LabImportOptions& options = {});

// The noise s.d. of a recorded curve y(x): each inner point against the
// straight line through its neighbours, the residuals scaled to unit
// variance under white noise, their median absolute value x 1.4826 (robust
// to the curve's few sharp bends). 0 for fewer than five points.
double RecordingNoiseSd(const std::vector<double>& x, const std::vector<double>& y);

// Adds `more`'s tests and warnings to `lab`; a test (sigma3, layers) that
// both hold is refused, naming both files.
void MergeLabData(LabData* lab, const LabData& more);

}  // namespace demcal
