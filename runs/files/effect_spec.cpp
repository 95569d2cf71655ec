#include "effect_spec.h"

#include <sstream>
#include <stdexcept>

#include "units.h"

namespace demcal {

EffectRequest ParseEffectSpec(const std::string& spec) {
  EffectRequest r;
  const size_t colon = spec.find(':');
  r.name = spec.substr(0, colon);
  if (r.name.empty())
    throw std::invalid_argument("--effect '" + spec + "': expected NAME:PARAM=VALUE");
  const EffectDefinition* def = FindEffect(r.name);
  if (colon == std::string::npos) return r;  // ApplyEffects reports unknown names
  std::stringstream rest(spec.substr(colon + 1));
  std::string item;
  while (std::getline(rest, item, ',')) {
    const size_t eq = item.find('=');
    if (eq == std::string::npos)
      throw std::invalid_argument("--effect '" + spec + "': '" + item + "' is not PARAM=VALUE");
    const std::string key = item.substr(0, eq);
    std::string unit = "-";
    if (def)
      for (const auto& p : def->parameters)
        if (p.name == key) unit = p.unit;
    r.values[key] = ParseQuantity(item.substr(eq + 1), unit);
  }
  return r;
}

}  // namespace demcal
