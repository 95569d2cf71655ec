// Membrane restraint: the rubber membrane round a triaxial specimen is
// stretched as the specimen bulges and presses on it (Henkel and Gilbert's
// correction, the other way round): hoop tension T = E_m t_m (R - R0) / R0
// gives an extra radial stress T / R on the soil, zero while the specimen is
// narrower than at the start of shear (a slack membrane pushes nothing). The
// recorded deviator is q = sigma_a - sigma_cell, so the soil's own deviator
// plus this stress. Neutral E_m t_m = 0.
#pragma once
#include <algorithm>

#include "effect.h"

namespace demcal {

EffectDefinition MembraneRestraintDefinition();

// Extra radial stress [Pa] of a membrane of modulus x thickness `et` [N/m]
// on a specimen of radius r that had radius r0 at the start of shear.
inline double MembraneRadialStress(double et, double r0, double r) {
  return et * std::max(0.0, r - r0) / (r0 * r);
}

}  // namespace demcal
