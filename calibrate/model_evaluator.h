// The seam between the calibration (and the diagnosis) and the DEM: a model
// run described as data (DemRequest), its result (DemResult), and the
// interface that runs batches of them (ModelEvaluator). calibrate/ builds
// requests and reads results; how runs are made - the executor's pool, MPI,
// the journal that serves repeated runs, the packing cache - is runs/'s
// business (runs/executor/dem_runner.h), and a test can put a fake model
// behind the same interface.
#pragma once
#include <cstdint>
#include <string>
#include <vector>

#include "calibrate/model_parameters.h"
#include "kernel/effects/effect.h"
#include "objectives/curve_objective.h"
#include "objectives/lab_data.h"

namespace demcal {

enum class DemRunKind { kTriaxial, kTensile };

struct DemRequest {
  DemRunKind kind = DemRunKind::kTriaxial;
  double sigma3_kpa = 100;
  int layers = 0;
  uint64_t seed = 1;
  double scale = 3, strain = 0.15, inertial_number = 8e-4;
  double loading_ramp_strain = 0;  // TriaxialOptions::loading_ramp_strain
  ModelParameters params;
  // Packings come from these clay parameters (common random numbers: the
  // calibration's start values, not the values being tried).
  MicroParameters packing_clay;
  std::vector<EffectRequest> effects;
};

struct DemResult {
  bool ok = false;
  std::string error;
  double wall_time_s = 0;
  bool from_journal = false;
  // Triaxial: deviator q [kPa] vs axial strain; tensile: tension [kN/m] vs
  // strain. Resampled at record points.
  std::vector<double> strain, value;
  // Triaxial: volumetric strain (compression positive) at the same points,
  // and the specimen radius at the start of shear [m]; empty / 0 for a
  // tensile run. The diagnosis linearises the boundary effects from them.
  std::vector<double> volumetric;
  double radius_m = 0;
  double peak = 0, strain_at_peak = 0;  // q [kPa] or ultimate tension [kN/m]
  double peak_grid_tension_kn_per_m = 0;
  double max_inertial_number = 0;
  size_t particles = 0;
};

struct RunnerStats {
  size_t dem_runs = 0, journal_hits = 0, failed = 0;
  double run_time_s = 0;  // summed wall time of the runs made now
  // Distinct runs an earlier process made (the journal of a --resume) that
  // this one used, and their summed wall time: so a resumed calibration's
  // summary still says what the whole calibration cost.
  size_t resumed_runs = 0;
  double resumed_run_time_s = 0;
  // Distinct runs taken from other journals, and their summed wall time
  // when they were made.
  size_t imported_runs = 0;
  double imported_run_time_s = 0;
  // Per Run() call (a batch: every worker waits at its end), the wall time
  // of each distinct run in it, made now or taken from a journal: what the
  // calibration's cost on other numbers of workers is estimated from.
  std::vector<std::vector<double>> batches;
};

// Wall time of `batches` on `workers` parallel workers, each batch's runs
// dealt longest first to the least loaded worker (as the executor's pool
// and MPI dispatch do: an estimate of the time on `workers` cores or on
// workers + 1 MPI ranks, rank 0 dispatching). Packing generation and start-
// up are not in it.
double EstimatedWallTime(const std::vector<std::vector<double>>& batches, int workers);

// Runs batches of model runs. Results come back in request order; a failed
// run comes back with ok = false and its error (Run does not throw for it).
class ModelEvaluator {
 public:
  virtual ~ModelEvaluator() = default;
  virtual std::vector<DemResult> Run(const std::vector<DemRequest>& requests) = 0;
  virtual RunnerStats stats() const = 0;
};

// The triaxial runs of every recorded test on every seed, test-major (all
// at `params` with `effects`; packings from `packing_clay`).
struct TestRunSettings {
  double scale = 3, strain = 0.15, inertial_number = 8e-4;
  MicroParameters packing_clay;
  double loading_ramp_strain = 0;  // DemRequest::loading_ramp_strain
};
std::vector<DemRequest> TestRequests(const LabData& tests, const std::vector<uint64_t>& seeds,
                                     const ModelParameters& params,
                                     const std::vector<EffectRequest>& effects,
                                     const TestRunSettings& settings);
// One curve per test: the mean over its seeds' runs (laid out as
// TestRequests orders them; all resampled on the same strain points).
std::vector<SimulatedCurve> MeanCurves(const LabData& tests, const std::vector<DemResult>& runs,
                                       size_t seeds);

// The error of the first failed run in [first, last), or "" when all ran.
std::string FirstRunError(std::vector<DemResult>::const_iterator first,
                          std::vector<DemResult>::const_iterator last);

}  // namespace demcal
