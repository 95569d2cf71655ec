// Optional physics effects, switched on by name. Each effect lives in one
// file (its description, parameters and evaluator) and is one row in the
// table of effect_registry.cpp. Every parameter has a neutral value at which
// the kernel runs exactly as without the effect.
#pragma once
#include <map>
#include <string>
#include <vector>

#include "../physics_model.h"

namespace demcal {

struct EffectParameter {
  std::string name;
  std::string unit;
  double neutral;  // value at which the effect is off
  double lower;    // admissible bounds (inclusive)
  double upper;
  std::string description;
  // A moderate, physically plausible strength: the diagnosis's fingerprint
  // step (kept small enough that the response is near linear) and the
  // strength of the diagnosis self-test's concealed effect.
  double typical = 0;
};

struct EffectDefinition {
  std::string name;
  std::string description;  // one line on the physics
  std::vector<EffectParameter> parameters;
  // Writes the effect's validated values (one per parameter, in order) into
  // the physics model.
  void (*apply)(const std::vector<double>& values, PhysicsModel& model);
  // Acts only between soil and geogrid particles: a plain-soil test runs
  // bit-identically without it (tested), so runners may leave it out there.
  bool geogrid_only = false;
};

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
