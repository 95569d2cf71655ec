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
  // Each resampled point of a recorded volume change (a drained test's
  // volumetric strain), when the recording has one: q alone leaves the
  // friction, the bond strengths and the stiffness trading against each
  // other (docs/studies/bridge_known_answer.md); the dilation separates them.
  double volumetric = 1.0;
};

struct ObjectiveOptions {
  int grid_points = 31;  // common strain grid per test
  ObjectiveWeights weights;
  // Residuals are divided by this stress [kPa] when positive (a noise level);
  // otherwise by the recorded peak of the test, so they are relative.
  double noise_kpa = 0;
  // The same for the volume change: divided by this strain [-] when
  // positive; otherwise by the recorded test's largest |volumetric strain|
  // (at least kVolumetricScaleFloor), so a test's volume-change term is its
  // relative RMSE as its q term is.
  double noise_volumetric = 0;
  // Extra weight per test, keyed by (sigma3 kPa, layers); default 1.
  std::map<std::pair<double, int>, double> test_weights;
};

struct TestFit {
  double sigma3_kpa = 0;
  int layers = 0;
  std::vector<double> grid, lab, sim;  // strain fraction, q [kPa]
  std::vector<double> sim_volumetric;  // on grid, when simulated (else empty)
  std::vector<double> lab_volumetric;  // on grid, when recorded (else empty)
  double sim_radius_m = 0;
  double rmse_kpa = 0;
  double rmse_relative = 0;  // over the recorded peak
  double peak_lab_kpa = 0, peak_sim_kpa = 0;
  double peak_error_kpa = 0;                // sim - lab
  double e50_lab_kpa = 0, e50_sim_kpa = 0;  // [kPa per unit strain]
  double e50_relative_error = 0;
  // The volume change's, when recorded (else 0): RMSE [-] and over the
  // residuals' scale (the recorded largest |volumetric strain|).
  double rmse_volumetric = 0;
  double rmse_volumetric_relative = 0;
};

// A recorded volume change smaller than this (0.1% strain, about a lab
// volume gauge's resolution on a 61.8 x 125 mm specimen) is not a scale:
// relative errors of a near-zero curve would weigh its noise without bound.
inline constexpr double kVolumetricScaleFloor = 1e-3;

struct ObjectiveResult {
  std::vector<double> residuals;
  double value = 0;  // sum of squared residuals
  std::vector<TestFit> tests;
};

// The residuals CompareCurves makes for recorded test `t`, in order: the
// curve's grid points, the peak, E50, and the volume change's grid points
// when recorded (a block that shares one specimen's noise).
size_t ResidualsPerTest(const TriaxialRecord& t, const ObjectiveOptions& options);

// Linear interpolation of (x, y) at xq; x increasing; xq within [x0, xn].
double Interpolate(const std::vector<double>& x, const std::vector<double>& y, double xq);

// Compares every recorded test with its simulated counterpart (same sigma3
// and layers): q, and the volume change where the test recorded one. A
// recorded test without a counterpart, or a recorded volume change the
// simulation did not produce, is an error that names it.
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
