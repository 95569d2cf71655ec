// The executor of model runs (calibrate/model_evaluator.h's interface):
// DEM runs of a calibration or diagnosis, executed through the shared run pool and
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

#include "calibrate/model_evaluator.h"
#include "kernel/specimen.h"
#include "runs/executor/triaxial_setup.h"

namespace demcal {

class AppendJournal;

// The kernel's inputs of a triaxial request (runs/executor/triaxial_setup.h):
// the packing of its packing_clay, the physics of its params with the
// effects that act on its layer count, the curve test's options. Throws for
// parameters out of their bounds.
TriaxialRun TriaxialRunFor(const DemRequest& request);

// The journal key of a run: a hash of everything the run's result depends
// on (the packing by its own key, `packing_key` = the run's
// PackingOptions::Key(), which the one-argument form derives), so equal
// requests share one run.
std::string RunKey(const DemRequest& request, const std::string& packing_key);
std::string RunKey(const DemRequest& request);

// Runs one request (never throws: failures come back with ok = false), on
// `prepared` (TriaxialRunFor of it) when given. `progress`, when set, sees
// the test's stages (long full-scale runs).
DemResult RunDemRequest(const DemRequest& request, const TriaxialRun* prepared,
                        const std::string& cache_dir, int threads, const ProgressFn& progress = {});
DemResult RunDemRequest(const DemRequest& request, const std::string& cache_dir, int threads,
                        const ProgressFn& progress = {});

class DemRunner : public ModelEvaluator {
 public:
  // Opens DIR/journal.csv (resume as for campaigns); `config_hash` must match.
  // retry_failed: runs the journal records as failed are run again instead
  // of replayed (after a fix, or for a blow-up that was the machine's).
  // `legacy_hashes`: the same configuration's hash as older journals carry.
  DemRunner(const std::string& journal_path, const std::string& config_hash, bool resume,
            std::string cache_dir, int workers, int threads_per_run, bool retry_failed = false,
            const std::vector<std::string>& legacy_hashes = {});
  ~DemRunner() override;

  // Results in request order; duplicates run once; finished runs journaled
  // as they finish; the rest run on all cores.
  std::vector<DemResult> Run(const std::vector<DemRequest>& requests) override;
  RunnerStats stats() const override { return stats_; }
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
  // A worker rank under mpirun (no journal): runs what rank 0 sends, then
  // returns the batch's results as rank 0 broadcasts them.
  std::vector<DemResult> RunAsWorkerRank(const std::vector<DemRequest>& requests);
  // A run made now (here or on a rank): journaled as `line`, counted, kept.
  void Finish(const std::string& key, DemResult r, const std::string& line);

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
