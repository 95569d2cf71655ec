// `demcal make-seed-data`: rebuilds the embedded seed-study curves from its tables.
#include <CLI/CLI.hpp>
#include <cstdio>
#include <fstream>
#include <memory>

#include "objectives/seed_study.h"
#include "runs/cli/subcommand.h"

namespace demcal {

namespace {

int CmdMakeSeedData(const std::string& out, const std::string& tensile_out) {
  std::ofstream(out) << seed::MakeSeedLabCsv();
  std::ofstream(tensile_out) << seed::MakeSeedTensileCsv();
  std::printf("wrote %s and %s\n", out.c_str(), tensile_out.c_str());
  return 0;
}

}  // namespace

namespace {
struct MakeSeedDataCommand {
  std::string seed_out = "objectives/data/seed_lab_curves.csv";
  std::string seed_tensile_out = "objectives/data/seed_geogrid_tensile.csv";
};
}  // namespace

Subcommand AddMakeSeedDataCommand(CLI::App& app) {
  auto s = std::make_shared<MakeSeedDataCommand>();
  CLI::App* ms =
      app.add_subcommand("make-seed-data",
                         "rebuild the embedded seed-study curves from its tables (see the rule "
                         "in the file's header)");
  ms->add_option("--out", s->seed_out, "lab CSV to write")->capture_default_str();
  ms->add_option("--tensile-out", s->seed_tensile_out, "geogrid target CSV to write")
      ->capture_default_str();

  return {ms, [s] { return CmdMakeSeedData(s->seed_out, s->seed_tensile_out); }};
}

}  // namespace demcal
