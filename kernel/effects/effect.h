// Optional physics effects, switched on by name: the table (built from
// effect_list.h), the requests, and their validation. Each effect lives in
// one file (its description, parameters, hooks) and is one row of
// effect_list.h. Every parameter has a neutral value at which the kernel
// runs exactly as without the effect.
#pragma once
#include <map>
#include <string>
#include <vector>

#include "../physics_model.h"
#include "effect_definition.h"

namespace demcal {

// A user's request: effect name and the parameter values given; parameters
// not given keep their neutral value.
struct EffectRequest {
  std::string name;
  std::map<std::string, double> values;
};

// `requests` without the geogrid-only effects when the specimen has no
// geogrid (layers == 0); unchanged otherwise.
std::vector<EffectRequest> EffectsActingOn(const std::vector<EffectRequest>& requests, int layers);

const std::vector<EffectDefinition>& EffectTable();
const EffectDefinition* FindEffect(const std::string& name);

// Validates every request (known effect, known parameter, value in bounds)
// and applies it. Throws std::invalid_argument naming the problem.
void ApplyEffects(const std::vector<EffectRequest>& requests, PhysicsModel& model);

}  // namespace demcal
