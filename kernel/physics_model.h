// The physics the kernel integrates, as plain data: pair parameters per group
// pair, wall parameters, damping, and the switches set by optional effects.
// Built from MicroParameters (and later the geogrid's) by the caller.
#pragma once
#include <cmath>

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
  double rolling_friction = 0;      // effect rolling_resistance; 0 = off
  double bond_weibull_modulus = 0;  // effect bond_strength_scatter; 0 = equal bonds
  // Its constants, set with the modulus so the contact loop does not
  // recompute them for every bond at every step: 1/m and Gamma(1 + 1/m).
  double bond_weibull_inv_modulus = 0, bond_weibull_gamma = 1;
  double viscous_ratio = 0;  // effect viscous_damping: beta; 0 = none
  double suction = 0;        // effect suction_cohesion: s [Pa]; 0 = dry
};

struct PhysicsModel {
  PairParams pair[kNumGroups][kNumGroups];
  double wall_modulus[kNumGroups] = {0, 0};  // E* of ball-wall contacts [Pa]
  double wall_inv_stiffness_ratio[kNumGroups] = {1, 1};
  double platen_friction = 0;  // effect platen_friction; 0 = frictionless
  // Boundary effects of the loading stage (side-wall target and recorded q).
  double membrane_modulus_thickness = 0;  // effect membrane_restraint [N/m]; 0 = off
  double pore_fluid_modulus = 0;          // effect undrained_pore_pressure [Pa]; 0 = drained
  double damping = 0.7;                   // local non-viscous damping

  bool SuctionEnabled() const {
    for (const auto& row : pair)
      for (const auto& p : row)
        if (p.suction > 0) return true;
    return false;
  }
  bool RollingEnabled() const {
    for (const auto& row : pair)
      for (const auto& p : row)
        if (p.rolling_friction > 0) return true;
    return false;
  }
};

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
