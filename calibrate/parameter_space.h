// The calibration's parameter space: named parameters ("clay.friction",
// "geogrid.bond_tensile_strength", "interface.grid_soil_friction") with unit,
// bounds, scale and free/fixed. Optimisers work in unit coordinates u in
// [0, 1] per free parameter (log-spaced where the scale is log), so steps and
// tolerances mean the same for a friction coefficient and a modulus in Pa.
#pragma once
#include <string>
#include <vector>

namespace demcal {

struct CalibrationParameter {
  std::string name;  // section.key, as in --params files
  std::string unit;  // SI unit of value/lower/upper ("-" for none)
  double value = 0;  // start (free) or the fixed value
  double lower = 0, upper = 0;
  bool log_scale = false;
  bool free = false;
  std::string description;
  // The range a physicist would accept (inside [lower, upper]; the search
  // range where nothing narrower is known) and why: a calibrated value
  // outside it, like one at a search bound, is a clue that the parameter
  // stands in for physics the model leaves out (CompensationFlags).
  double plausible_lower = 0, plausible_upper = 0;
  std::string plausible_why;
  // Set by ParameterSpace::PinFreeValues: FromUnit maps exactly pinned_unit
  // back to pinned_value, so a point read from a file survives the unit
  // round trip bit for bit (its runs are the very runs that file's
  // calibration made, and a journal serves them).
  bool pinned = false;
  double pinned_unit = 0, pinned_value = 0;
};

class ParameterSpace {
 public:
  ParameterSpace() = default;
  explicit ParameterSpace(std::vector<CalibrationParameter> parameters);

  const std::vector<CalibrationParameter>& parameters() const { return parameters_; }
  std::vector<CalibrationParameter>& mutable_parameters() { return parameters_; }
  const CalibrationParameter* Find(const std::string& name) const;
  CalibrationParameter* Find(const std::string& name);

  // Names of the free parameters, in order (the optimiser's coordinates).
  std::vector<std::string> FreeNames() const;
  size_t FreeCount() const;

  // Free values <-> unit coordinates (clamped to [0, 1]).
  std::vector<double> ToUnit(const std::vector<double>& free_values) const;
  std::vector<double> FromUnit(const std::vector<double>& unit) const;
  std::vector<double> FreeValues() const;
  void SetFreeValues(const std::vector<double>& values);

  // Pins every free parameter's current value to its unit coordinate (see
  // CalibrationParameter::pinned). Other unit coordinates map as before.
  void PinFreeValues();

  // Frees exactly `names` (all others fixed). Unknown names are an error.
  void SetFree(const std::vector<std::string>& names);

  // Every parameter: lower < upper (both > 0 on a log scale) and the value
  // inside its bounds. On failure *error names the parameter and what to do.
  bool IsValid(std::string* error) const;

 private:
  std::vector<CalibrationParameter> parameters_;
};

// A free parameter at a bound of its search range (within `margin` of it
// in unit coordinates) or outside its plausible range: the calibration's
// optimum pressed against a limit, which is how a free parameter absorbs
// an effect the model leaves out (a friction of 1.2 for a rolling
// resistance). `reason` says which limit, in words.
struct CompensationFlag {
  std::string parameter;
  double value = 0, lower = 0, upper = 0;
  std::string reason;
};
std::vector<CompensationFlag> CompensationFlags(const ParameterSpace& space, double margin = 0.02);

// The grid's rib particle radius [m]: geometry a config sets, never frees.
inline constexpr const char* kGridRibRadiusParameter = "geogrid.rib_radius";

// Known calibration parameter names with their admissible SI ranges, taken
// from the kernel's descriptor table (clay.*, geogrid.*) plus
// geogrid.rib_radius, interface.grid_soil_friction and effect.NAME.PARAM (the effects table, at
// their neutral values). Returns false for an unknown name.
bool LookupParameter(const std::string& name, CalibrationParameter* out);

// The seed study's calibration space (Table 5 defaults as start values):
// kappa* = kappa-bar* = 1.5 and lambda-bar = 1 fixed; bounds wide enough for
// reinforced clay. Nothing free: the stages free their own parameters.
ParameterSpace DefaultParameterSpace();

}  // namespace demcal
