#include "calibration_job.h"

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <stdexcept>

#include "runs/executor/append_journal.h"
#include "runs/executor/dem_runner.h"
#include "runs/executor/rank_dispatch.h"
#include "runs/files/calibration_report.h"

namespace demcal {

CalibrationSummary RunCalibration(const CalibrationConfig& config, const LabData& lab,
                                  const TensileTarget& tensile,
                                  const CalibrationRunOptions& options) {
  std::string err;
  if (!config.IsValid(&err)) throw std::invalid_argument(config.source + ": " + err);
  const CalibrationConfig resolved = ResolveDrainage(config, lab);
  if (!resolved.IsValid(&err)) throw std::invalid_argument(config.source + ": " + err);
  const auto t0 = std::chrono::steady_clock::now();
  std::filesystem::create_directories(options.out_dir);
  // Keyed without the budgets (a spent bridge resumes with a larger one);
  // journals written before that carry the hash with them, also accepted.
  DemRunner runner(options.out_dir + "/journal.csv",
                   TextHash(resolved.Describe(false) + "\n" + options.data_identity),
                   options.resume, options.cache_dir, options.workers, resolved.threads_per_run,
                   options.retry_failed,
                   {TextHash(resolved.Describe(true) + "\n" + options.data_identity)});
  // Under mpirun every rank runs the calibration (the same decisions from
  // the same broadcast results); rank 0 alone prints and writes.
  const bool root = RankIndex() == 0;
  runner.set_verbose(!options.quiet && root);
  CalibrationLog log;
  if (!options.quiet && root)
    log = [t0](const std::string& m) {
      const double t = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      std::fprintf(stderr, "[%7.1f s] %s\n", t, m.c_str());
    };
  for (const std::string& j : options.reuse_journals) {
    const size_t n = runner.ImportRuns(j);
    if (log)
      log("reusing the finished runs of " + j + " where they are this calibration's (" +
          std::to_string(n) + " offered)");
  }
  return Calibrate(
      resolved, lab, tensile, options.stages, runner, log, [&](const CalibrationSummary& s) {
        if (root)
          WriteCalibrationOutputs(resolved, lab, tensile, s, options.out_dir, options.report);
      });
}

}  // namespace demcal
