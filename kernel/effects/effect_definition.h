// What an effect tells the registry: its name, physics, parameters with
// units, bounds and neutral values, and how it writes them into the model.
#pragma once
#include <string>
#include <vector>

namespace demcal {

struct PhysicsModel;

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
  // How the first parameter can be measured outside the triaxial curves
  // (an apparatus calibration or a separate test), where such a test
  // exists: what the diagnosis advises when the curves cannot see the
  // effect (the value then goes into the params file, not into a fit).
  // Empty for particle-scale parameters no test measures.
  std::string direct_measurement;
};

}  // namespace demcal
