#include "lab_data.h"

#include <cmath>

#include "objectives/csv_table.h"

namespace demcal {

const TriaxialRecord* LabData::Find(double sigma3_kpa, int layers) const {
  for (const auto& t : tests)
    if (std::fabs(t.sigma3_kpa - sigma3_kpa) < 1e-9 && t.layers == layers) return &t;
  return nullptr;
}

TensileTarget ParseTensileCsv(const std::string& text, const std::string& source) {
  const CsvTable t = ReadCsvTable(text, source);
  if (t.header.size() != 2 || t.header[0] != "ultimate_tension_kN_per_m" ||
      t.header[1] != "strain_at_ultimate")
    FailAt(source, t.header_line,
           "the header must be 'ultimate_tension_kN_per_m,strain_at_ultimate'");
  if (t.rows.size() != 1)
    FailAt(source, t.header_line, "a tensile target file holds exactly one data row");
  const auto& row = t.rows[0];
  const int ln = t.lines[0];
  if (row.size() != 2) FailAt(source, ln, "needs two cells");
  TensileTarget g;
  for (int k = 0; k < 2; ++k)
    if (!ParseNumberCell(row[k], k == 0 ? &g.ultimate_tension_kn_per_m : &g.strain_at_ultimate))
      FailAt(source, ln,
             "column '" + t.header[k] + "' holds '" + row[k] +
                 "', not a number; write plain decimal numbers (no units in cells)");
  if (g.ultimate_tension_kn_per_m <= 0)
    FailAt(source, ln, "ultimate_tension_kN_per_m must be positive");
  if (g.strain_at_ultimate <= 0) FailAt(source, ln, "strain_at_ultimate must be positive");
  if (g.strain_at_ultimate > 1)
    FailAt(source, ln, "strain_at_ultimate looks like percent; give it as a fraction (13% = 0.13)");
  return g;
}

}  // namespace demcal
