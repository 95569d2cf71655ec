#include "micro_parameters.h"

#include <sstream>

namespace demcal {

const std::vector<ParameterInfo>& MicroParameterTable() {
  using M = MicroParameters;
  static const std::vector<ParameterInfo> table = {
      {"friction", "-", 0.0, 10.0, false, false,
       "Coulomb friction coefficient of the linear contact", &M::friction},
      {"effective_modulus", "Pa", 0.0, 1e13, true, true,
       "linear-contact effective modulus E* (kn = A E*/L)", &M::effective_modulus},
      {"stiffness_ratio", "-", 0.0, 100.0, true, false,
       "normal-to-shear stiffness ratio kappa* = kn/ks", &M::stiffness_ratio},
      {"bond_effective_modulus", "Pa", 0.0, 1e13, false, true,
       "parallel-bond effective modulus E-bar* (kn-bar = E-bar*/L)", &M::bond_effective_modulus},
      {"bond_stiffness_ratio", "-", 0.0, 100.0, true, false,
       "parallel-bond stiffness ratio kappa-bar*", &M::bond_stiffness_ratio},
      {"bond_radius_multiplier", "-", 0.0, 10.0, true, false,
       "parallel-bond radius multiplier lambda-bar (R-bar = lambda-bar min R)",
       &M::bond_radius_multiplier},
      {"bond_tensile_strength", "Pa", 0.0, 1e13, false, true,
       "parallel-bond tensile strength sigma-bar_c", &M::bond_tensile_strength},
      {"bond_cohesion", "Pa", 0.0, 1e13, false, true, "parallel-bond cohesion c-bar",
       &M::bond_cohesion},
      {"bond_friction_angle", "deg", 0.0, 89.0, false, false,
       "parallel-bond friction angle phi-bar", &M::bond_friction_angle},
      {"moment_contribution", "-", 0.0, 1.0, false, false,
       "moment-contribution factor beta-bar in the bond stresses", &M::moment_contribution},
      {"bond_bending_factor", "-", 0.0, 1.0, true, true,
       "fraction of the bond's solid-section bending and twisting stiffness (I-bar, J-bar); "
       "below 1 a bond that bends more easily than it stretches (a woven geogrid rib)",
       &M::bond_bending_factor, /*only_when_set=*/true},
      {"density", "kg/m^3", 0.0, 1e5, true, false, "particle density", &M::density},
      {"damping", "-", 0.0, 1.0, false, false, "local non-viscous damping coefficient",
       &M::damping},
      // The packing seats at about 0.36-0.41 whatever is asked (measured at
      // scale 4: docs/lab_data.md, "Specimens"); the porosity sets the count,
      // and outside this range the specimen would not keep its size.
      {"porosity", "-", kPorosityMin, kPorosityMax, false, false,
       "packing porosity before consolidation: it sets the particle count, and the "
       "packing seats at about 0.36-0.41 whatever is asked, so outside this range the "
       "specimen would not keep its size",
       &M::porosity},
  };
  return table;
}

bool ParameterInfo::WrittenFor(const MicroParameters& m) const {
  return !only_when_set || m.*field != MicroParameters{}.*field;
}

const ParameterInfo* FindMicroParameter(const std::string& name) {
  for (const auto& p : MicroParameterTable())
    if (name == p.name) return &p;
  return nullptr;
}

bool MicroParameters::IsValid(std::string* error) const {
  for (const auto& p : MicroParameterTable()) {
    const double v = this->*p.field;
    const bool low_ok = p.lower_open ? v > p.lower : v >= p.lower;
    const bool high_ok = v <= p.upper;
    if (!(low_ok && high_ok)) {  // also catches NaN
      if (error) {
        std::ostringstream s;
        s << "parameter '" << p.name << "' = " << v << " " << p.unit
          << " is outside its admissible range " << (p.lower_open ? "(" : "[") << p.lower << ", "
          << p.upper << "]"
          << " (" << p.description << "); give a value in SI units inside it";
        *error = s.str();
      }
      return false;
    }
  }
  return true;
}

}  // namespace demcal
