// `demcal analyze-lab`: Duncan-Chang and Mohr-Coulomb analysis of recorded
// triaxial tests, written as CSV tables and PNG/SVG figures.
#pragma once
#include <nlohmann/json.hpp>
#include <string>

#include "objectives/lab_data.h"

namespace demcal {

// Writes DIR/duncan_chang.csv, duncan_chang_tests.csv, mohr_coulomb.csv,
// reinforcement_R.csv, equivalent_confinement.csv, summary.json and the
// figures; returns the summary.
nlohmann::json AnalyzeLab(const LabData& lab, const std::string& dir, bool plots = true);

}  // namespace demcal
