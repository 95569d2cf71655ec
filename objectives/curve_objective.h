// Distances between simulated and recorded tests: residual vectors (for
// Ceres) and scalar objectives (for NLopt), built on a common strain grid.
#pragma once
#include <map>
#include <utility>
#include <vector>

#include "objectives/lab_data.h"

namespace demcal {

struct SimulatedCurve {
  double sigma3_kpa = 0;
  int layers = 0;
  std::vector<double> axial_strain;  // fraction, increasing
  std::vector<double> deviator_stress_kpa;
  // Optional (empty / 0 when not simulated): compression positive, and the
  // specimen radius at the start of shear [m].
  std::vector<double> volumetric_strain;
  double radius_m = 0;
};

struct ObjectiveWeights {
  double curve = 1.0;       // each resampled point
  double peak = 1.0;        // peak deviator
  double e50 = 0.5;         // secant modulus at half the peak
  double tension = 1.0;     // geogrid ultimate tension
  double elongation = 1.0;  // geogrid strain at ultimate
};

struct ObjectiveOptions {
  int grid_points = 31;  // common strain grid per test
  ObjectiveWeights weights;
  // Residuals are divided by this stress [kPa] when positive (a noise level);
  // otherwise by the recorded peak of the test, so they are relative.
  double noise_kpa = 0;
  // Extra weight per test, keyed by (sigma3 kPa, layers); default 1.
  std::map<std::pair<double, int>, double> test_weights;
};

struct TestFit {
  double sigma3_kpa = 0;
  int layers = 0;
  std::vector<double> grid, lab, sim;  // strain fraction, q [kPa]
  std::vector<double> sim_volumetric;  // on grid, when simulated (else empty)
  double sim_radius_m = 0;
  double rmse_kpa = 0;
  double rmse_relative = 0;  // over the recorded peak
  double peak_lab_kpa = 0, peak_sim_kpa = 0;
  double peak_error_kpa = 0;                // sim - lab
  double e50_lab_kpa = 0, e50_sim_kpa = 0;  // [kPa per unit strain]
  double e50_relative_error = 0;
};

struct ObjectiveResult {
  std::vector<double> residuals;
  double value = 0;  // sum of squared residuals
  std::vector<TestFit> tests;
};

// Linear interpolation of (x, y) at xq; x increasing; xq within [x0, xn].
double Interpolate(const std::vector<double>& x, const std::vector<double>& y, double xq);

// Compares every recorded test with its simulated counterpart (same sigma3
// and layers). A recorded test without one is an error that names it.
ObjectiveResult CompareCurves(const LabData& lab, const std::vector<SimulatedCurve>& sims,
                              const ObjectiveOptions& options = {});

struct TensileOutcome {
  double ultimate_tension_kn_per_m = 0;
  double strain_at_ultimate = 0;
};
// Appends the geogrid terms (relative errors, weighted) to `result`.
void AddTensileTerms(const TensileTarget& target, const TensileOutcome& sim,
                     const ObjectiveWeights& weights, ObjectiveResult* result);

}  // namespace demcal
