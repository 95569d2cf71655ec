// The DEM runs of a calibration, executed through the shared run pool and
// journaled (one AppendJournal line per finished run, keyed by a hash of
// everything that defines the run), so repeated parameter vectors, the
// centre points of Jacobians and whole replays after --resume are served
// from the journal instead of being rerun.
#pragma once
#include <cstdint>
#include <map>
#include <memory>
#include <set>
#include <string>
#include <vector>

#include "kernel/effects/effect.h"
#include "kernel/specimen.h"
#include "objectives/curve_objective.h"
#include "objectives/lab_data.h"
#include "runs/params_file.h"

namespace demcal {

class AppendJournal;

enum class DemRunKind { kTriaxial, kTensile };

struct DemRequest {
  DemRunKind kind = DemRunKind::kTriaxial;
  double sigma3_kpa = 100;
  int layers = 0;
  uint64_t seed = 1;
  double scale = 3, strain = 0.15, inertial_number = 8e-4;
  double loading_ramp_strain = 0;  // TriaxialOptions::loading_ramp_strain
  ParamsFile params;
  // Packings come from these clay parameters (common random numbers: the
  // calibration's start values, not the values being tried).
  MicroParameters packing_clay;
  std::vector<EffectRequest> effects;
  std::string Key() const;  // hash of everything above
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

// Runs one request (never throws: failures come back with ok = false).
// `progress`, when set, sees the test's stages (long full-scale runs).
DemResult RunDemRequest(const DemRequest& request, const std::string& cache_dir, int threads,
                        const ProgressFn& progress = {});

// The triaxial runs of every recorded test on every seed, test-major (all
// at `params` with `effects`; packings from `packing_clay`).
struct TestRunSettings {
  double scale = 3, strain = 0.15, inertial_number = 8e-4;
  MicroParameters packing_clay;
};
std::vector<DemRequest> TestRequests(const LabData& tests, const std::vector<uint64_t>& seeds,
                                     const ParamsFile& params,
                                     const std::vector<EffectRequest>& effects,
                                     const TestRunSettings& settings);
// One curve per test: the mean over its seeds' runs (laid out as
// TestRequests orders them; all resampled on the same strain points).
std::vector<SimulatedCurve> MeanCurves(const LabData& tests, const std::vector<DemResult>& runs,
                                       size_t seeds);

// The error of the first failed run in [first, last), or "" when all ran.
std::string FirstRunError(std::vector<DemResult>::const_iterator first,
                          std::vector<DemResult>::const_iterator last);

struct RunnerStats {
  size_t dem_runs = 0, journal_hits = 0, failed = 0;
  double run_time_s = 0;  // summed wall time of the runs made now
  // Distinct runs an earlier process made (the journal of a --resume) that
  // this one used, and their summed wall time: so a resumed calibration's
  // summary still says what the whole calibration cost.
  size_t resumed_runs = 0;
  double resumed_run_time_s = 0;
  // Distinct runs taken from other journals (ImportRuns), and their
  // summed wall time when they were made.
  size_t imported_runs = 0;
  double imported_run_time_s = 0;
};

class CalibrationRunner {
 public:
  // Opens DIR/journal.csv (resume as for campaigns); `config_hash` must match.
  // retry_failed: runs the journal records as failed are run again instead
  // of replayed (after a fix, or for a blow-up that was the machine's).
  CalibrationRunner(const std::string& journal_path, const std::string& config_hash, bool resume,
                    std::string cache_dir, int workers, int threads_per_run,
                    bool retry_failed = false);
  ~CalibrationRunner();

  // Results in request order; duplicates run once; finished runs journaled
  // as they finish; the rest run on all cores.
  std::vector<DemResult> Run(const std::vector<DemRequest>& requests);
  const RunnerStats& stats() const { return stats_; }
  // Makes the finished runs of another run journal (a calibration's, a
  // diagnosis's) available as if they were in this one. A run's key hashes
  // everything the run depends on, so a run found there is the run that
  // would be made here; a run used is copied into this journal, so a resume
  // does not need the other file. Failed runs are not taken. Returns how
  // many runs it offers; a file that is not a run journal is an error.
  size_t ImportRuns(const std::string& journal_path);
  // Progress lines on stderr: each finished run of a batch, and a heartbeat
  // of running tests every 30 s.
  void set_verbose(bool v) { verbose_ = v; }

 private:
  std::unique_ptr<AppendJournal> journal_;
  std::map<std::string, DemResult> done_;
  struct ImportedRun {
    std::string line;  // as journaled, copied into this journal when used
    DemResult result;
  };
  std::map<std::string, ImportedRun> imported_;
  std::set<std::string> resumed_used_;  // earlier-process runs counted in stats_
  std::string cache_dir_;
  int workers_, threads_per_run_;
  RunnerStats stats_;
  bool verbose_ = false;
};

}  // namespace demcal
