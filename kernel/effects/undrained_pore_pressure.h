// Undrained pore pressure: the recordings are consolidated-undrained, so a
// specimen that tends to contract builds pore pressure u = (K_w / n) eps_v
// (eps_v compression positive; K_w / n the pore fluid's bulk modulus over
// the porosity, smaller for a partly saturated clay), and the skeleton feels
// the effective confining stress sigma3 - u. The deviator is the same in
// total and effective stress. Neutral K_w / n = 0 (drained).
#pragma once
#include "effect.h"

namespace demcal {

EffectDefinition UndrainedPorePressureDefinition();

// Pore pressure [Pa] for fluid modulus over porosity `k` [Pa] and
// volumetric strain `ev` since the start of shear (compression positive).
inline double UndrainedPorePressure(double k, double ev) { return k * ev; }

}  // namespace demcal
