// Undrained pore pressure: the recordings are consolidated-undrained, so a
// specimen that tends to contract builds pore pressure u = (K_w / n) eps_v
// (eps_v compression positive; K_w / n the pore fluid's bulk modulus over
// the porosity, smaller for a partly saturated clay), and the skeleton feels
// the effective confining stress sigma3 - u. The deviator is the same in
// total and effective stress. Neutral K_w / n = 0 (drained).
#pragma once
#include "effect_definition.h"
#include "loading_boundary.h"

namespace demcal {

// Pore pressure [Pa] for fluid modulus over porosity `k` [Pa] and
// volumetric strain ev (compression positive).
inline double PorePressureOfVolumeChange(double k, double ev) { return k * ev; }

struct UndrainedPorePressure : LoadingBoundaryHooks {
  struct Params {
    double fluid_modulus_over_porosity = 0;  // K_w / n [Pa]
  };
  static EffectDefinition Definition();
  static bool Active(const Params& p) { return p.fluid_modulus_over_porosity > 0; }
  static double PorePressure(const Params& p, const LoadingBoundaryState& s) {
    return PorePressureOfVolumeChange(p.fluid_modulus_over_porosity, (s.v0 - s.v) / s.v0);
  }
  static void AddSideStress(const Params& p, const LoadingBoundaryState& s, double& target) {
    target -= PorePressure(p, s);
  }
  static void Record(const Params& p, const LoadingBoundaryState& s, CurvePoint& pt) {
    pt.pore_pressure = PorePressure(p, s);
  }
};

}  // namespace demcal
