// One run of a campaign: the parameter values of a design row applied to the
// base parameters, the test run, the requested outputs extracted.
#pragma once
#include <cstdint>
#include <string>
#include <vector>

#include "runs/campaign/campaign_spec.h"
#include "runs/files/params_file.h"

namespace demcal {

struct RunInput {
  size_t index = 0;            // row * seeds + seed_index
  size_t row = 0;              // design row
  uint64_t seed = 1;           // packing seed
  std::vector<double> values;  // one per varied parameter, in SI units
};

struct RunOutcome {
  bool ok = false;
  std::vector<double> outputs;  // one per spec.outputs (NaN when failed)
  double wall_time_s = 0;
  std::string error;  // when !ok
};

// Every run of the campaign, in index order.
std::vector<RunInput> ExpandCampaign(const CampaignSpec& spec);

// Runs one; never throws: failures (blow-ups, bad combinations) come back
// with ok = false and the error text.
RunOutcome RunCampaignRun(const CampaignSpec& spec, const ModelParameters& base, const RunInput& in,
                          const std::string& cache_dir);

}  // namespace demcal
