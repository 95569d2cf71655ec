// Global sensitivity analysis: Morris elementary effects and Sobol' indices
// (Saltelli sampling; Saltelli 2010 first-order and Jansen total-effect
// estimators) with bootstrap confidence intervals. The model is evaluated by
// the caller (a campaign's runs), so each method is split into "make the
// samples" and "analyse the outputs".
#pragma once
#include <cstdint>
#include <vector>

#include "runs/campaign/experiment_design.h"

namespace demcal {

// --- Morris ---------------------------------------------------------------
struct MorrisDesign {
  int factors = 0, trajectories = 0, levels = 4;
  double delta = 0;          // step in unit coordinates, p / (2 (p - 1))
  UnitDesign points;         // trajectories * (factors + 1) rows
  std::vector<int> moved;    // for row r > trajectory start: factor changed
  std::vector<double> step;  // +delta or -delta for that row
};
MorrisDesign MakeMorrisDesign(int factors, int trajectories, uint64_t seed, int levels = 4);

struct MorrisIndex {
  double mu = 0, mu_star = 0, sigma = 0;     // of the elementary effects (unit scale)
  int effects = 0;                           // elementary effects used (failed runs drop)
  double mu_star_low = 0, mu_star_high = 0;  // 95% bootstrap CI over trajectories
};
// outputs[r] is the model output at design.points[r]; NaN marks a failed run,
// whose effects are left out.
std::vector<MorrisIndex> AnalyseMorris(const MorrisDesign& design,
                                       const std::vector<double>& outputs, int bootstrap = 200,
                                       uint64_t seed = 1);

// --- Sobol' (Saltelli) ------------------------------------------------------
struct SaltelliDesign {
  int factors = 0, base = 0;
  // Rows: A (base), B (base), then AB_1 ... AB_d (base each) where AB_i is A
  // with column i taken from B: base * (d + 2) runs.
  UnitDesign points;
};
SaltelliDesign MakeSaltelliDesign(int factors, int base);

struct SobolIndex {
  double first = 0, total = 0;
  double first_low = 0, first_high = 0, total_low = 0, total_high = 0;  // 95% CI
};
std::vector<SobolIndex> AnalyseSobol(const SaltelliDesign& design,
                                     const std::vector<double>& outputs, int bootstrap = 200,
                                     uint64_t seed = 1);

}  // namespace demcal
