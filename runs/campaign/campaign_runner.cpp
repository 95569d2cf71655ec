#include "campaign_runner.h"

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <vector>

#include "runs/campaign/campaign_journal.h"
#include "runs/executor/packing_cache.h"
#include "runs/executor/run_pool.h"
#include "runs/files/lab_files.h"
#include "runs/files/params_file.h"

namespace demcal {

namespace {
double Since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}
}  // namespace

// Progress line: done/total, failures, rate, time left.
void PrintCampaignProgress(size_t done, size_t total, size_t failed, size_t ran, double elapsed,
                           bool force) {
  static double last = -1e9;
  if (!force && elapsed - last < 2.0) return;
  last = elapsed;
  const double rate = elapsed > 0 ? ran / elapsed : 0;
  const double left = rate > 0 ? (total - done) / rate : 0;
  std::fprintf(stderr,
               "[%7.1f s] campaign %zu/%zu runs done, %zu failed, %.2f runs/s, ~%.0f s left\n",
               elapsed, done, total, failed, rate, left);
}

CampaignSummary RunCampaignLocal(const CampaignSpec& spec, const CampaignOptions& o) {
  const auto t0 = std::chrono::steady_clock::now();
  std::filesystem::create_directories(o.out_dir);
  const ModelParameters base =
      spec.base_params.empty() ? ModelParameters{} : ReadParamsFile(spec.base_params);
  const std::vector<RunInput> runs = ExpandCampaign(spec);
  CampaignJournal journal(o.out_dir + "/journal.csv", spec, o.resume);
  std::vector<size_t> pending;
  for (const RunInput& r : runs)
    if (!journal.rows().count(r.index)) pending.push_back(r.index);
  CampaignSummary s;
  s.total = runs.size();
  s.already_done = runs.size() - pending.size();
  s.workers = PoolWorkers(o.workers, spec.threads_per_run, pending.size());
  const std::string cache = o.cache_dir.empty() ? DefaultCacheDir() : o.cache_dir;
  size_t failed = 0;
  for (const auto& [i, row] : journal.rows()) failed += !row.outcome.ok;
  std::vector<RunOutcome> outcomes(pending.size());
  RunPool(
      pending.size(), s.workers,
      [&](size_t k) { outcomes[k] = RunCampaignRun(spec, base, runs[pending[k]], cache); },
      [&](size_t k) {
        journal.Append(runs[pending[k]], outcomes[k]);
        ++s.ran;
        failed += !outcomes[k].ok;
        if (!o.quiet)
          PrintCampaignProgress(s.already_done + s.ran, s.total, failed, s.ran, Since(t0), false);
      });
  s.failed = failed;
  s.wall_time_s = Since(t0);
  if (!o.quiet) PrintCampaignProgress(s.total, s.total, failed, s.ran, s.wall_time_s, true);
  WriteCampaignResults(spec, o.out_dir, o.report);
  return s;
}

}  // namespace demcal
