// A campaign: one kind of test run many times over a design of parameter
// values and packing seeds. Read from TOML (see docs/campaigns.md).
#pragma once
#include <cstdint>
#include <string>
#include <vector>

#include "runs/campaign/experiment_design.h"

namespace demcal {

enum class CampaignTest { kTriaxial, kTensile, kIshigami };

struct CampaignSpec {
  std::string name = "campaign";
  // The test.
  CampaignTest test = CampaignTest::kTriaxial;
  double sigma3_kpa = 100, scale = 3, strain = 0.15;
  int layers = 0;
  double ishigami_sleep_s = 0;  // kIshigami: seconds per run (for runner tests)
  // Parameters varied: "clay.NAME", "geogrid.NAME", "interface.grid_soil_friction",
  // "effect.EFFECT.PARAM", or x1..xd for kIshigami.
  std::vector<ParameterRange> parameters;
  // Design.
  std::string method = "lhs";  // factorial | lhs | sobol | morris | saltelli
  int runs = 10, levels = 4, trajectories = 10, base = 64;
  uint64_t design_seed = 1;
  // Outputs recorded per run (names as in summary.json).
  std::vector<std::string> outputs;
  // Replicates over packing seeds.
  std::vector<uint64_t> seeds = {1};
  int threads_per_run = 1;
  std::string base_params;  // optional --params file for everything not varied
  std::string source;       // where it was read from
  std::string text;         // the TOML text (its hash keys the journal)

  UnitDesign Design() const;  // rows of unit coordinates
  size_t TotalRuns() const { return Design().size() * seeds.size(); }
};

CampaignSpec ParseCampaignToml(const std::string& text, const std::string& source);

// Outputs each test kind can report.
const std::vector<std::string>& KnownOutputs(CampaignTest test);

}  // namespace demcal
