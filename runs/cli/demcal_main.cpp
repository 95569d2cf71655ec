// The demcal program: one subcommand per job, each in its own cmd_*.cpp.
#include <CLI/CLI.hpp>
#include <cstdio>
#include <exception>
#include <vector>

#include "runs/cli/subcommand.h"
#include "runs/executor/rank_dispatch.h"

int main(int argc, char** argv) {
  using namespace demcal;
  CLI::App app{
      "demcal: DEM triaxial kernel for geogrid-reinforced clay, calibrated against lab tests"};
  app.require_subcommand(1);
  const std::vector<Subcommand> commands = {
      AddTriaxialCommand(app),  AddBenchCommand(app),        AddTensileCommand(app),
      AddCalibrateCommand(app), AddSyntheticLabCommand(app), AddCampaignCommand(app),
      AddMicroCommand(app),     AddDiagnoseCommand(app),     AddDiagnoseSelftestCommand(app),
      AddEffectsCommand(app),   AddAnalyzeLabCommand(app),   AddMakeSeedDataCommand(app),
  };
  CLI11_PARSE(app, argc, argv);
  try {
    for (const Subcommand& c : commands)
      if (c.app->parsed()) return c.run();
  } catch (const std::exception& ex) {
    std::fprintf(stderr, "demcal: error: %s\n", ex.what());
    // Under mpirun the other ranks may be waiting for this one.
    AbortRanks(2);
    return 2;
  }
  return 0;
}
