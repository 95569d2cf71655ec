// The physics the kernel integrates, as plain data: pair parameters per group
// pair (with every pair effect's coefficients), wall parameters, damping,
// and the boundary coefficients set by optional effects. Built from
// MicroParameters (and the geogrid's) by the caller.
#pragma once
#include <cmath>
#include <tuple>

#include "effects/effect_list.h"
#include "micro_parameters.h"
#include "parallel_bond.h"
#include "particle_data.h"

namespace demcal {

struct PairParams {
  double modulus = 0;              // E* [Pa]
  double inv_stiffness_ratio = 1;  // 1/kappa*
  double friction = 0;             // mu
  double bond_modulus = 0;         // E-bar* [Pa]
  double bond_inv_stiffness_ratio = 1;
  double bond_radius_multiplier = 1;
  double bond_bending_factor = 1;  // scales the bond's I-bar and J-bar
  BondStrength strength;
  PairEffectParams effects;  // each pair effect's, neutral by default: Coeffs<E>(pp)
};

// The coefficients of pair effect E for a group pair.
template <class E>
typename E::Params& Coeffs(PairParams& pp) {
  return std::get<typename E::Params>(pp.effects);
}
template <class E>
const typename E::Params& Coeffs(const PairParams& pp) {
  return std::get<typename E::Params>(pp.effects);
}

struct PhysicsModel {
  PairParams pair[kNumGroups][kNumGroups];
  double wall_modulus[kNumGroups] = {0, 0};  // E* of ball-wall contacts [Pa]
  double wall_inv_stiffness_ratio[kNumGroups] = {1, 1};
  // The wall law's friction at the platens (0 = frictionless, the study's;
  // effect platen_friction sets it).
  double platen_friction = 0;
  double damping = 0.7;           // local non-viscous damping
  BoundaryEffectParams boundary;  // the loading-stage boundary effects': BoundaryCoeffs<E>(model)

  // Some boundary effect is active (the loading stage then calls their hooks).
  bool HasBoundaryEffects() const {
    bool any = false;
    ForEachBoundaryEffect([&](auto e) {
      using E = decltype(e);
      any = any || E::Active(std::get<typename E::Params>(boundary));
    });
    return any;
  }

  // Some pair effect acts beyond touching (the pair loop then keeps pairs
  // in its reach).
  bool ActsAtDistance() const {
    return AnyPairEffect([](auto e) { return decltype(e)::kReach; });
  }
  // Some pair effect adds a moment (the pair loop compiled with moments).
  bool HasContactMoments() const {
    return AnyPairEffect([](auto e) { return decltype(e)::kContactMoment; });
  }
  // Whether a pair effect for which has_hook(E{}) is active on any group pair.
  template <class HasHook>
  bool AnyPairEffect(HasHook has_hook) const {
    bool any = false;
    ForEachPairEffect([&](auto e) {
      using E = decltype(e);
      if (!has_hook(e)) return;
      for (const auto& row : pair)
        for (const auto& p : row) any = any || E::Active(Coeffs<E>(p));
    });
    return any;
  }
};

template <class E>
typename E::Params& BoundaryCoeffs(PhysicsModel& m) {
  return std::get<typename E::Params>(m.boundary);
}
template <class E>
const typename E::Params& BoundaryCoeffs(const PhysicsModel& m) {
  return std::get<typename E::Params>(m.boundary);
}

inline PairParams PairParamsFrom(const MicroParameters& m) {
  PairParams p;
  p.modulus = m.effective_modulus;
  p.inv_stiffness_ratio = 1.0 / m.stiffness_ratio;
  p.friction = m.friction;
  p.bond_modulus = m.bond_effective_modulus;
  p.bond_inv_stiffness_ratio = 1.0 / m.bond_stiffness_ratio;
  p.bond_radius_multiplier = m.bond_radius_multiplier;
  p.bond_bending_factor = m.bond_bending_factor;
  p.strength.tensile = m.bond_tensile_strength;
  p.strength.cohesion = m.bond_cohesion;
  p.strength.tan_friction = std::tan(m.bond_friction_angle * M_PI / 180.0);
  p.strength.beta = m.moment_contribution;
  return p;
}

// A model in which every group pair uses one material (plain clay).
inline PhysicsModel SingleMaterialModel(const MicroParameters& m) {
  PhysicsModel model;
  const PairParams p = PairParamsFrom(m);
  for (auto& row : model.pair)
    for (auto& q : row) q = p;
  for (int g = 0; g < kNumGroups; ++g) {
    model.wall_modulus[g] = m.effective_modulus;
    model.wall_inv_stiffness_ratio[g] = 1.0 / m.stiffness_ratio;
  }
  model.damping = m.damping;
  return model;
}

// Clay, geogrid and their interface: soil-soil pairs use the clay, grid-grid
// pairs the grid (its bonds make the ribs), soil-grid pairs the linear law
// with the clay's modulus (the softer body sets the contact stiffness) and
// their own friction coefficient, without bonds.
inline PhysicsModel ReinforcedModel(const MicroParameters& clay, const MicroParameters& grid,
                                    double grid_soil_friction) {
  PhysicsModel model = SingleMaterialModel(clay);
  const int s = static_cast<int>(Group::kSoil), g = static_cast<int>(Group::kGrid);
  model.pair[g][g] = PairParamsFrom(grid);
  PairParams mixed = PairParamsFrom(clay);
  mixed.friction = grid_soil_friction;
  mixed.bond_modulus = 0;
  model.pair[s][g] = model.pair[g][s] = mixed;
  model.wall_modulus[g] = grid.effective_modulus;
  model.wall_inv_stiffness_ratio[g] = 1.0 / grid.stiffness_ratio;
  return model;
}

}  // namespace demcal
