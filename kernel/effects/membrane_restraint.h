// Membrane restraint: the rubber membrane round a triaxial specimen is
// stretched as the specimen bulges and presses on it (Henkel and Gilbert's
// correction, the other way round): hoop tension T = E_m t_m (R - R0) / R0
// gives an extra radial stress T / R on the soil, zero while the specimen is
// narrower than at the start of shear (a slack membrane pushes nothing). The
// recorded deviator is q = sigma_a - sigma_cell, so the soil's own deviator
// plus this stress. Neutral E_m t_m = 0.
#pragma once
#include <algorithm>

#include "effect_definition.h"
#include "loading_boundary.h"

namespace demcal {

inline double MembraneRadialStress(double et, double r0, double r) {
  return et * std::max(0.0, r - r0) / (r0 * r);
}

struct MembraneRestraint : LoadingBoundaryHooks {
  struct Params {
    double modulus_thickness = 0;  // E_m t_m [N/m]
  };
  static EffectDefinition Definition();
  static bool Active(const Params& p) { return p.modulus_thickness > 0; }
  static void AddSideStress(const Params& p, const LoadingBoundaryState& s, double& target) {
    target += MembraneRadialStress(p.modulus_thickness, s.r0, s.r);
  }
  static void Record(const Params& p, const LoadingBoundaryState& s, CurvePoint& pt) {
    pt.membrane_stress = MembraneRadialStress(p.modulus_thickness, s.r0, s.r);
    pt.deviator_stress += pt.membrane_stress;
  }
};

}  // namespace demcal
