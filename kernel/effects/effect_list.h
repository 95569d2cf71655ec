// The registry of effects: one row per effect, in the order `demcal
// effects` lists them and the diagnosis tries them. The pair effects among
// them (those deriving from PairEffectHooks) are compiled into the contact
// law; their coefficients sit in every PairParams.
#pragma once
#include <tuple>

#include "../pair_kinematics.h"
#include "bond_strength_scatter.h"
#include "grid_interface_adhesion.h"
#include "grid_interface_suction.h"
#include "loading_boundary.h"
#include "membrane_restraint.h"
#include "pair_effect.h"
#include "platen_friction.h"
#include "rolling_resistance.h"
#include "suction_cohesion.h"
#include "undrained_pore_pressure.h"
#include "viscous_damping.h"

namespace demcal {

using EffectTypes = EffectList<RollingResistance, PlatenFriction, GridInterfaceAdhesion,
                               MembraneRestraint, UndrainedPorePressure, BondStrengthScatter,
                               ViscousDamping, SuctionCohesion, GridInterfaceSuction>;

using PairEffects = PairEffectsOf<EffectTypes>::type;  // a tuple of the pair effects
using PairEffectParams = PairEffectParamsOf<PairEffects>::type;

using BoundaryEffects = BoundaryEffectsOf<EffectTypes>::type;  // the loading-boundary ones
using BoundaryEffectParams = PairEffectParamsOf<BoundaryEffects>::type;

// Calls f(E{}) for every pair effect E, in the registry's order.
template <class F>
DEMCAL_LAW_INLINE void ForEachPairEffect(F&& f) {
  std::apply([&](auto... e) { (f(e), ...); }, PairEffects{});
}
// Calls f(E{}) for every boundary effect E, in the registry's order.
template <class F>
void ForEachBoundaryEffect(F&& f) {
  std::apply([&](auto... e) { (f(e), ...); }, BoundaryEffects{});
}

}  // namespace demcal
