// Linearised fingerprints of the boundary effects. membrane_restraint and
// undrained_pore_pressure act only through the side wall's target stress
// (sigma3 + sigma_m(R) - u(eps_v)), so at their neutral value the response
// of the recorded deviator is, to first order, the change of the confining
// stress times the slope of q over sigma3 at the same axial strain (plus the
// membrane's own share, which the recorded q contains):
//   membrane:  dq = (dq/dsigma3 + 1) sigma_m,  sigma_m = E_m t_m (R - R0) / (R0 R)
//   pore:      dq = -(dq/dsigma3) u,           u = (K_w / n) eps_v
// with R from the run's volumetric and axial strain and dq/dsigma3 from the
// same runs at the other recorded pressures. Unlike a finite difference
// (a second DEM run), this has none of the trajectory divergence that makes
// a small effect's finite difference at scale 3 indistinguishable from chaos.
#pragma once
#include <string>
#include <vector>

#include "objectives/curve_objective.h"

namespace demcal {

// True for the effects that LinearisedBoundaryResponse knows.
bool HasLinearisedResponse(const std::string& effect);

// The response [kPa] of every residual (test-major, each test's grid) to
// `effect`'s first parameter moved from neutral by `step`, linearised about
// the simulated curves `fits` (with sim_volumetric and sim_radius_m).
// Returns false, leaving `out` untouched, when the effect has no linearised
// form or the fits lack what it needs (no volumetric strain, or a layer
// count recorded at one pressure only and no plain tests to take the slope
// from); the caller then falls back to a finite difference.
bool LinearisedBoundaryResponse(const std::string& effect, double step,
                                const std::vector<TestFit>& fits, std::vector<double>* out);

// dq/dsigma3 [-] of test `t` at each of its grid points, from the fits at
// the other pressures with the same layer count (central differences
// between neighbours in sigma3, one-sided at the ends), or from the plain
// tests when its layer count has one pressure only. Empty when neither
// gives two pressures.
std::vector<double> DeviatorSlopeOverConfinement(const std::vector<TestFit>& fits, size_t t);

}  // namespace demcal
