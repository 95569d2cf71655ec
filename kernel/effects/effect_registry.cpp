// The effect table, built from the registry (effect_list.h), and the
// validation of requests.
#include <sstream>
#include <stdexcept>

#include "effect.h"
#include "effect_list.h"

namespace demcal {

namespace {
template <class... E>
std::vector<EffectDefinition> DefinitionsOf(EffectList<E...>) {
  return {E::Definition()...};
}
}  // namespace

const std::vector<EffectDefinition>& EffectTable() {
  static const std::vector<EffectDefinition> table = DefinitionsOf(EffectTypes{});
  return table;
}

const EffectDefinition* FindEffect(const std::string& name) {
  for (const auto& e : EffectTable())
    if (e.name == name) return &e;
  return nullptr;
}

std::vector<EffectRequest> EffectsActingOn(const std::vector<EffectRequest>& requests, int layers) {
  if (layers > 0) return requests;
  std::vector<EffectRequest> out;
  for (const auto& r : requests) {
    const EffectDefinition* def = FindEffect(r.name);
    if (!def || !def->geogrid_only) out.push_back(r);  // unknown names fail in ApplyEffects
  }
  return out;
}

void ApplyEffects(const std::vector<EffectRequest>& requests, PhysicsModel& model) {
  for (const auto& r : requests) {
    const EffectDefinition* def = FindEffect(r.name);
    if (!def) {
      std::ostringstream s;
      s << "unknown effect '" << r.name << "'; known effects:";
      for (const auto& e : EffectTable()) s << " " << e.name;
      s << " (see 'demcal effects')";
      throw std::invalid_argument(s.str());
    }
    std::vector<double> values;
    for (const auto& p : def->parameters) values.push_back(p.neutral);
    for (const auto& [key, value] : r.values) {
      size_t k = 0;
      while (k < def->parameters.size() && def->parameters[k].name != key) ++k;
      if (k == def->parameters.size()) {
        std::ostringstream s;
        s << "effect '" << r.name << "' has no parameter '" << key << "'; its parameters:";
        for (const auto& p : def->parameters) s << " " << p.name;
        throw std::invalid_argument(s.str());
      }
      const auto& p = def->parameters[k];
      if (!(value >= p.lower && value <= p.upper)) {
        std::ostringstream s;
        s << "effect '" << r.name << "': " << key << " = " << value << " " << p.unit
          << " is outside [" << p.lower << ", " << p.upper << "]; neutral (off) is " << p.neutral;
        throw std::invalid_argument(s.str());
      }
      values[k] = value;
    }
    def->apply(values, model);
  }
}

}  // namespace demcal
