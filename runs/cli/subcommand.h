// One subcommand of the demcal program: Add*Command registers its options
// on the program and returns what runs it once the command line is parsed
// (one file per subcommand, cmd_*.cpp; demcal_main.cpp lists them).
#pragma once
#include <CLI/CLI.hpp>
#include <functional>

namespace demcal {

struct Subcommand {
  CLI::App* app = nullptr;
  std::function<int()> run;  // the exit code
};

Subcommand AddTriaxialCommand(CLI::App& app);
Subcommand AddBenchCommand(CLI::App& app);
Subcommand AddTensileCommand(CLI::App& app);
Subcommand AddCalibrateCommand(CLI::App& app);
Subcommand AddSyntheticLabCommand(CLI::App& app);
Subcommand AddCampaignCommand(CLI::App& app);
Subcommand AddMicroCommand(CLI::App& app);
Subcommand AddDiagnoseCommand(CLI::App& app);
Subcommand AddDiagnoseSelftestCommand(CLI::App& app);
Subcommand AddEffectsCommand(CLI::App& app);
Subcommand AddAnalyzeLabCommand(CLI::App& app);
Subcommand AddMakeSeedDataCommand(CLI::App& app);

}  // namespace demcal
