// `demcal effects`: the optional physics effects, with units and bounds.
#include <CLI/CLI.hpp>
#include <cstdio>
#include <memory>
#include <nlohmann/json.hpp>

#include "kernel/effects/effect.h"
#include "runs/cli/subcommand.h"

namespace demcal {

namespace {

int CmdEffects(bool json) {
  if (json) {
    nlohmann::json list = nlohmann::json::array();
    for (const auto& e : EffectTable()) {
      nlohmann::json params = nlohmann::json::array();
      for (const auto& p : e.parameters)
        params.push_back({{"name", p.name},
                          {"unit", p.unit},
                          {"neutral", p.neutral},
                          {"lower", p.lower},
                          {"upper", p.upper},
                          {"typical", p.typical},
                          {"description", p.description}});
      list.push_back(
          {{"name", e.name},
           {"description", e.description},
           {"geogrid_only", e.geogrid_only},
           {"direct_measurement",
            e.direct_measurement.empty() ? nlohmann::json() : nlohmann::json(e.direct_measurement)},
           {"parameters", params}});
    }
    std::printf("%s\n", list.dump(2).c_str());
    return 0;
  }
  for (const auto& e : EffectTable()) {
    std::printf("%s%s\n  %s\n", e.name.c_str(),
                e.geogrid_only ? " (acts between grid and soil only: not run on plain tests)" : "",
                e.description.c_str());
    for (const auto& p : e.parameters)
      std::printf("  - %s [%s]: neutral %g, bounds [%g, %g], typical %g; %s\n", p.name.c_str(),
                  p.unit.c_str(), p.neutral, p.lower, p.upper, p.typical, p.description.c_str());
    if (!e.direct_measurement.empty())
      std::printf("  measured directly: %s\n", e.direct_measurement.c_str());
  }
  return 0;
}

}  // namespace

namespace {
struct EffectsCommand {
  bool effects_json = false;
};
}  // namespace

Subcommand AddEffectsCommand(CLI::App& app) {
  auto s = std::make_shared<EffectsCommand>();
  CLI::App* e = app.add_subcommand("effects", "list the optional physics effects");
  e->add_flag("--json", s->effects_json, "as JSON");

  return {e, [s] { return CmdEffects(s->effects_json); }};
}

}  // namespace demcal
