// MPI dispatch of campaign runs (OpenMPI from Debian). Compiled with MPI when
// CMake finds it; rank 0 hands out run indices one at a time (dynamic
// scheduling) and journals every result the moment it arrives.
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <memory>
#include <sstream>
#include <stdexcept>

#include "runs/campaign/campaign_journal.h"
#include "runs/campaign/campaign_runner.h"
#include "runs/executor/packing_cache.h"
#include "runs/files/params_file.h"

#ifdef DEMCAL_WITH_MPI
// The C API only: the deprecated C++ bindings need a library we do not link.
#define OMPI_SKIP_MPICXX 1
#define MPICH_SKIP_MPICXX 1
#include <mpi.h>
#endif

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

#ifdef DEMCAL_WITH_MPI
namespace {
constexpr int kTagWork = 1, kTagResult = 2;

std::string Serialize(size_t index, const RunOutcome& o) {
  std::ostringstream s;
  s.precision(17);
  s << index << "\n" << o.ok << "\n" << o.wall_time_s << "\n" << o.outputs.size() << "\n";
  for (double v : o.outputs) s << v << "\n";
  s << o.error;
  return s.str();
}

RunOutcome Deserialize(const std::string& text, size_t* index) {
  std::istringstream s(text);
  RunOutcome o;
  size_t n = 0;
  std::string line;
  std::getline(s, line);
  *index = std::stoul(line);
  std::getline(s, line);
  o.ok = line == "1";
  std::getline(s, line);
  o.wall_time_s = std::strtod(line.c_str(), nullptr);
  std::getline(s, line);
  n = std::stoul(line);
  for (size_t k = 0; k < n; ++k) {
    std::getline(s, line);
    o.outputs.push_back(std::strtod(line.c_str(), nullptr));  // "nan" parses as NaN
  }
  std::getline(s, o.error, '\0');
  return o;
}
}  // namespace
#endif

CampaignSummary RunCampaignMpi(const CampaignSpec& spec, const CampaignOptions& o) {
#ifndef DEMCAL_WITH_MPI
  return RunCampaignLocal(spec, o);
#else
  int initialized = 0;
  MPI_Initialized(&initialized);
  if (!initialized) MPI_Init(nullptr, nullptr);
  int rank = 0, size = 1;
  MPI_Comm_rank(MPI_COMM_WORLD, &rank);
  MPI_Comm_size(MPI_COMM_WORLD, &size);
  CampaignSummary s;
  if (size == 1) {
    s = RunCampaignLocal(spec, o);
    MPI_Finalize();
    return s;
  }
  const ModelParameters base =
      spec.base_params.empty() ? ModelParameters{} : ReadParamsFile(spec.base_params);
  const std::vector<RunInput> runs = ExpandCampaign(spec);
  const std::string cache = o.cache_dir.empty() ? DefaultCacheDir() : o.cache_dir;
  s.ranks = size;
  s.workers = size - 1;
  s.total = rank == 0 ? runs.size() : 0;  // workers report nothing
  if (rank == 0) {
    const double t0 = MPI_Wtime();
    std::string error;
    std::vector<size_t> pending;
    std::unique_ptr<CampaignJournal> journal;
    try {
      std::filesystem::create_directories(o.out_dir);
      journal = std::make_unique<CampaignJournal>(o.out_dir + "/journal.csv", spec, o.resume);
      for (const RunInput& r : runs)
        if (!journal->rows().count(r.index)) pending.push_back(r.index);
    } catch (const std::exception& e) {
      error = e.what();  // stop the workers before reporting it
    }
    s.already_done = runs.size() - pending.size();
    size_t failed = 0, next = 0;
    if (journal)
      for (const auto& [i, row] : journal->rows()) failed += !row.outcome.ok;
    int active = 0;
    for (int w = 1; w < size; ++w) {
      long long idx = -1;
      if (error.empty() && next < pending.size()) {
        idx = static_cast<long long>(pending[next++]);
        ++active;
      }
      MPI_Send(&idx, 1, MPI_LONG_LONG, w, kTagWork, MPI_COMM_WORLD);
    }
    while (active > 0) {
      MPI_Status st;
      MPI_Probe(MPI_ANY_SOURCE, kTagResult, MPI_COMM_WORLD, &st);
      int len = 0;
      MPI_Get_count(&st, MPI_CHAR, &len);
      std::string buf(static_cast<size_t>(len), '\0');
      MPI_Recv(buf.data(), len, MPI_CHAR, st.MPI_SOURCE, kTagResult, MPI_COMM_WORLD,
               MPI_STATUS_IGNORE);
      size_t index = 0;
      const RunOutcome out = Deserialize(buf, &index);
      journal->Append(runs[index], out);
      ++s.ran;
      failed += !out.ok;
      long long idx = -1;
      if (next < pending.size()) {
        idx = static_cast<long long>(pending[next++]);
      } else {
        --active;
      }
      MPI_Send(&idx, 1, MPI_LONG_LONG, st.MPI_SOURCE, kTagWork, MPI_COMM_WORLD);
      if (!o.quiet)
        PrintCampaignProgress(s.already_done + s.ran, s.total, failed, s.ran, MPI_Wtime() - t0,
                              false);
    }
    s.failed = failed;
    s.wall_time_s = MPI_Wtime() - t0;
    if (!error.empty()) {
      MPI_Finalize();
      throw std::invalid_argument(error);
    }
    journal.reset();
    if (!o.quiet) PrintCampaignProgress(s.total, s.total, failed, s.ran, s.wall_time_s, true);
    WriteCampaignResults(spec, o.out_dir, o.report);
  } else {
    while (true) {
      long long idx = -1;
      MPI_Recv(&idx, 1, MPI_LONG_LONG, 0, kTagWork, MPI_COMM_WORLD, MPI_STATUS_IGNORE);
      if (idx < 0) break;
      const RunOutcome out = RunCampaignRun(spec, base, runs[static_cast<size_t>(idx)], cache);
      const std::string msg = Serialize(static_cast<size_t>(idx), out);
      MPI_Send(msg.data(), static_cast<int>(msg.size()), MPI_CHAR, 0, kTagResult, MPI_COMM_WORLD);
    }
  }
  MPI_Finalize();
  return s;
#endif
}

}  // namespace demcal
