// History carried by one candidate pair of the neighbour list. It survives
// neighbour-list rebuilds (transferred by pair identity) and particle
// reordering.
#pragma once
#include <cstdint>

#include "parallel_bond.h"
#include "vec3.h"

namespace demcal {

struct ContactState {
  Vec3 fs;         // linear shear force on the first particle [N]
  Vec3 mr;         // rolling-resistance moment on the first particle [N m]
  BondLoads bond;  // parallel-bond loads (meaningful when bonded)
};

// Per-pair status bits, kept in their own compact array so the contact loop
// reads one byte, not a whole ContactState, for the many pairs not in contact.
enum PairFlag : uint8_t {
  kTouching = 1,  // linear contact active (overlap > 0)
  kBonded = 2,    // intact parallel bond
  kSliding = 4,   // linear contact at the Coulomb limit
};

// One logged bond failure.
struct BondBreak {
  uint64_t step = 0;
  uint32_t tag_i = 0, tag_j = 0;
  BondFailure mode = BondFailure::kNone;
  double x = 0, y = 0, z = 0;  // contact point [m]
  uint8_t group_i = 0, group_j = 0;
};

}  // namespace demcal
