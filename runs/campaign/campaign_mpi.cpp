// Campaign runs across MPI ranks through the executor's dispatch
// (runs/executor/rank_dispatch.h, the same as the calibration's): rank 0
// hands out run indices one at a time and journals every result the moment
// it arrives.
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <memory>
#include <sstream>
#include <stdexcept>

#include "runs/campaign/campaign_journal.h"
#include "runs/campaign/campaign_runner.h"
#include "runs/executor/packing_cache.h"
#include "runs/executor/rank_dispatch.h"
#include "runs/files/params_file.h"

namespace demcal {

void PrintCampaignProgress(size_t done, size_t total, size_t failed, size_t ran, double elapsed,
                           bool force);

bool MpiAvailable() {
#ifdef DEMCAL_WITH_MPI
  // Only when started by mpirun: a plain run must not initialise MPI.
  return std::getenv("OMPI_COMM_WORLD_SIZE") != nullptr || std::getenv("PMI_SIZE") != nullptr;
#else
  return false;
#endif
}

namespace {
// A run's outcome as the text a rank sends (17 digits: doubles round trip).
std::string Serialize(const RunOutcome& o) {
  std::ostringstream s;
  s.precision(17);
  s << o.ok << "\n" << o.wall_time_s << "\n" << o.outputs.size() << "\n";
  for (double v : o.outputs) s << v << "\n";
  s << o.error;
  return s.str();
}

RunOutcome Deserialize(const std::string& text) {
  std::istringstream s(text);
  RunOutcome o;
  std::string line;
  std::getline(s, line);
  o.ok = line == "1";
  std::getline(s, line);
  o.wall_time_s = std::strtod(line.c_str(), nullptr);
  std::getline(s, line);
  const size_t n = std::stoul(line);
  for (size_t k = 0; k < n; ++k) {
    std::getline(s, line);
    o.outputs.push_back(std::strtod(line.c_str(), nullptr));  // "nan" parses as NaN
  }
  std::getline(s, o.error, '\0');
  return o;
}
}  // namespace

CampaignSummary RunCampaignMpi(const CampaignSpec& spec, const CampaignOptions& o) {
  if (!DistributedRanks()) return RunCampaignLocal(spec, o);
  const ModelParameters base =
      spec.base_params.empty() ? ModelParameters{} : ReadParamsFile(spec.base_params);
  const std::vector<RunInput> runs = ExpandCampaign(spec);
  const std::string cache = o.cache_dir.empty() ? DefaultCacheDir() : o.cache_dir;
  CampaignSummary s;
  s.ranks = RankCount();
  s.workers = RankCount() - 1;
  auto run = [&](size_t index) {
    return Serialize(RunCampaignRun(spec, base, runs[index], cache));
  };
  if (RankIndex() != 0) {  // workers report nothing
    DispatchToRanks({}, run, {});
    return s;
  }
  s.total = runs.size();
  const auto t0 = std::chrono::steady_clock::now();
  auto elapsed = [&] {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  };
  std::string error;
  std::vector<size_t> pending;
  std::unique_ptr<CampaignJournal> journal;
  try {
    std::filesystem::create_directories(o.out_dir);
    journal = std::make_unique<CampaignJournal>(o.out_dir + "/journal.csv", spec, o.resume);
    for (const RunInput& r : runs)
      if (!journal->rows().count(r.index)) pending.push_back(r.index);
  } catch (const std::exception& e) {
    error = e.what();  // the workers are stopped (an empty batch) before it is reported
    pending.clear();
  }
  s.already_done = runs.size() - pending.size();
  size_t failed = 0;
  if (journal)
    for (const auto& [i, row] : journal->rows()) failed += !row.outcome.ok;
  DispatchToRanks(pending, run, [&](size_t index, const std::string& text) {
    const RunOutcome out = Deserialize(text);
    journal->Append(runs[index], out);
    ++s.ran;
    failed += !out.ok;
    if (!o.quiet)
      PrintCampaignProgress(s.already_done + s.ran, s.total, failed, s.ran, elapsed(), false);
  });
  s.failed = failed;
  s.wall_time_s = elapsed();
  if (!error.empty()) throw std::invalid_argument(error);
  journal.reset();
  if (!o.quiet) PrintCampaignProgress(s.total, s.total, failed, s.ran, s.wall_time_s, true);
  WriteCampaignResults(spec, o.out_dir, o.report);
  return s;
}

}  // namespace demcal
