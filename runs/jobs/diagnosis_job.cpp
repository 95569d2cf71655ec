#include "diagnosis_job.h"

#include <fmt/format.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <stdexcept>

#include "calibrate/diagnosis/diagnosis_steps.h"
#include "runs/executor/append_journal.h"
#include "runs/executor/dem_runner.h"
#include "runs/executor/rank_dispatch.h"
#include "runs/files/diagnosis_report.h"

namespace demcal {

DiagnosisSummary RunDiagnosis(const LabData& lab, const ModelParameters& params,
                              const DiagnosisJobOptions& o) {
  const auto t0 = std::chrono::steady_clock::now();
  // Under mpirun every rank runs the diagnosis from the same broadcast
  // results (runs/executor/rank_dispatch.h); rank 0 alone prints and writes.
  const bool root = RankIndex() == 0;
  DiagnosisLog log;
  if (!o.quiet && root)
    log = [t0](const std::string& m) {
      const double t = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      std::fprintf(stderr, "[%7.1f s] diagnose: %s\n", t, m.c_str());
    };
  // Checked before the journal is opened, so a refused call leaves no file.
  const DiagnosisProblem problem = PrepareDiagnosis(lab, params, o);
  std::filesystem::create_directories(o.out_dir);
  std::string describe = "diagnosis v1\n";
  describe += "scale=" + ExactNumber(o.scale) + "\nstrain=" + ExactNumber(o.strain) +
              "\nI=" + ExactNumber(o.inertial_number) + "\n";
  if (o.loading_ramp_strain != 0) describe += "ramp=" + ExactNumber(o.loading_ramp_strain) + "\n";
  if (log && o.scale < 2 && o.loading_ramp_strain == 0)
    log("note: at scale " + ExactNumber(o.scale) +
        " an abrupt start sends a stress wave through the specimen (performance.md "
        "\"Start-up of the loading\"); the calibration's target-scale runs start over "
        "--loading-ramp 0.002, and a diagnosis of their parameters should too");
  DemRunner runner(o.out_dir + "/journal.csv", TextHash(describe + o.data_identity), o.resume,
                   o.cache_dir, o.workers, 1, o.retry_failed);
  runner.set_verbose(!o.quiet && root);
  for (const std::string& j : o.reuse_journals) {
    const size_t n = runner.ImportRuns(j);
    if (log)
      log(fmt::format(
          "reusing the finished runs of {} where they are this diagnosis's ({} offered)", j, n));
  }
  DiagnosisSummary s = Diagnose(problem, runner, log);
  s.wall_time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  if (root) WriteDiagnosisReport(lab, o, s, o.out_dir, o.report);
  return s;
}

}  // namespace demcal
