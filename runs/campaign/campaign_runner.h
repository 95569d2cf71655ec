// Runs a campaign: on all local cores by default (a pool of workers pulling
// runs dynamically), or across MPI ranks when started under mpirun (rank 0
// dispatches and journals, the others run). Either way every finished run is
// journaled at once and the result table does not depend on how it ran.
#pragma once
#include <string>

#include "runs/campaign/campaign_spec.h"

namespace demcal {

struct CampaignOptions {
  std::string out_dir = "results/campaign";
  bool resume = false;
  int workers = 0;  // local pool size; 0 = cores / threads per run
  std::string cache_dir;
  bool quiet = false;
  bool report = true;  // sensitivity, charts and report.md (tables are always written)
};

struct CampaignSummary {
  size_t total = 0, already_done = 0, ran = 0, failed = 0;
  double wall_time_s = 0;
  int ranks = 1, workers = 1;
};

// Local pool. Throws std::invalid_argument for configuration problems.
CampaignSummary RunCampaignLocal(const CampaignSpec& spec, const CampaignOptions& options);
// Under MPI (all ranks call it); falls back to the local pool on one rank.
CampaignSummary RunCampaignMpi(const CampaignSpec& spec, const CampaignOptions& options);
bool MpiAvailable();

// results.csv, timings.csv, results.h5 and, with `report`, the sensitivity
// tables, charts and report.md; all from the journal.
void WriteCampaignResults(const CampaignSpec& spec, const std::string& out_dir, bool report);

}  // namespace demcal
