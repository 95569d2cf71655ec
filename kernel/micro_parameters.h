// Micro-parameters of one bonded-particle material (PFC linearpbond), with a
// descriptor table giving every parameter a name, SI unit and admissible
// bounds, so the CLI, the TOML reader and the calibration layer read the same
// definitions instead of repeating them.
#pragma once
#include <string>
#include <vector>

namespace demcal {

// The packing porosities the generator turns into a specimen of the asked
// size (GeneratePacking; measured at scale 4, docs/lab_data.md "Specimens").
inline constexpr double kPorosityMin = 0.30, kPorosityMax = 0.55;

struct MicroParameters {
  double friction = 0.3;                 // Coulomb coefficient mu [-]
  double effective_modulus = 4.4e6;      // E* of the linear contact [Pa]
  double stiffness_ratio = 1.5;          // kappa* = kn/ks [-]
  double bond_effective_modulus = 33e3;  // parallel-bond E-bar* [Pa]
  double bond_stiffness_ratio = 1.5;     // kappa-bar* [-]
  double bond_radius_multiplier = 1.0;   // lambda-bar [-]
  double bond_tensile_strength = 15e3;   // sigma-bar_c [Pa]
  double bond_cohesion = 15e3;           // c-bar [Pa]
  double bond_friction_angle = 0.0;      // phi-bar [deg]
  double moment_contribution = 1.0;      // beta-bar [-]
  // Fraction of the solid section's bending and twisting stiffness
  // (I-bar = f pi R-bar^4 / 4, J-bar = 2 I-bar) [-]. 1 (PFC's) unless set;
  // written and keyed only when set, so earlier files and runs are as they
  // were.
  double bond_bending_factor = 1.0;
  double density = 2650.0;  // particle density [kg/m^3]
  double damping = 0.7;     // local non-viscous damping [-]
  double porosity = 0.45;   // packing porosity [-]

  // Returns true when every value is inside its admissible bounds; otherwise
  // fills *error with the first offending parameter and what to do.
  bool IsValid(std::string* error) const;
};

struct ParameterInfo {
  const char* name;
  const char* unit;  // SI unit of the stored value ("-" for none)
  double lower;      // admissible range (inclusive lower, exclusive when
  double upper;      // lower_open is set)
  bool lower_open;
  bool log_scale;  // natural scale for a calibration search
  const char* description;
  double MicroParameters::*field;
  // Written to params files and run keys only when it differs from
  // MicroParameters{}'s value (parameters added after journals existed).
  bool only_when_set = false;

  // Whether a params file or a run key shows this parameter of m.
  bool WrittenFor(const MicroParameters& m) const;
};

// The descriptor table for MicroParameters, in declaration order.
const std::vector<ParameterInfo>& MicroParameterTable();
const ParameterInfo* FindMicroParameter(const std::string& name);

}  // namespace demcal
