#include "command_line.h"

#include <stdexcept>

#include "runs/cli/subcommand.h"

namespace demcal {

namespace {
const char* kAbout =
    "demcal: DEM triaxial kernel for geogrid-reinforced clay, calibrated against lab tests";
}  // namespace

std::vector<Subcommand> AddAllCommands(CLI::App& app) {
  return {
      AddTriaxialCommand(app),  AddBenchCommand(app),        AddTensileCommand(app),
      AddCalibrateCommand(app), AddSyntheticLabCommand(app), AddCampaignCommand(app),
      AddMicroCommand(app),     AddDiagnoseCommand(app),     AddDiagnoseSelftestCommand(app),
      AddEffectsCommand(app),   AddAnalyzeLabCommand(app),   AddMakeSeedDataCommand(app),
  };
}

int RunCommandLine(const std::vector<std::string>& args, std::ostream& out, std::ostream& err) {
  CLI::App app{kAbout};
  app.require_subcommand(1);
  const std::vector<Subcommand> commands = AddAllCommands(app);
  std::vector<std::string> copy = args;
  std::vector<char*> argv;
  for (std::string& a : copy) argv.push_back(a.data());
  try {
    app.parse(static_cast<int>(argv.size()), argv.data());
  } catch (const CLI::ParseError& e) {
    return app.exit(e, out, err);
  }
  for (const Subcommand& c : commands)
    if (c.app->parsed()) return c.run();
  return 0;
}

std::vector<CommandOption> CommandOptions(const std::string& command) {
  CLI::App app{kAbout};
  const std::vector<Subcommand> commands = AddAllCommands(app);
  for (const Subcommand& c : commands) {
    if (c.app->get_name() != command) continue;
    std::vector<CommandOption> list;
    for (const CLI::Option* o : c.app->get_options()) {
      CommandOption co;
      if (o->get_positional() && o->get_lnames().empty()) {
        co.name = o->get_name(true, false);
        co.positional = true;
      } else if (!o->get_lnames().empty()) {
        co.name = o->get_lnames().front();
      } else {
        continue;  // a short name only
      }
      if (co.name == "help") continue;
      co.help = o->get_description();
      co.flag = o->get_expected_min() == 0;  // add_flag sets expected(0)
      co.repeatable = !co.flag && (o->get_expected_max() > 1 || o->get_items_expected_max() > 1);
      list.push_back(co);
    }
    return list;
  }
  throw std::invalid_argument("no demcal command named '" + command + "'");
}

}  // namespace demcal
