// The version of the kernel's results. It changes whenever a change of the
// kernel can change any result: a contact law, the integrator, the walls,
// the packing, a protocol, the order of a floating-point sum. Packings,
// runs and journals are keyed by it, so a cached packing, a journaled run
// or a resumed journal of another version is never served as this one's.
// tests/test_physics_version.cpp fails when the kernel's results change
// while this number does not.
#pragma once
#include <string>

namespace demcal {

// 2: the pair law without most of its divisions and roots, forces summed by
// fixed particle blocks, the packing's neighbour rebuilds counting radius
// growth (docs/performance.md, "Physics version 2").
inline constexpr int kPhysicsVersion = 2;

// What keys and journal headers append: nothing for version 1 (the keys
// written before versions existed stay valid), " physics=N" after.
inline std::string PhysicsVersionTag(int version = kPhysicsVersion) {
  return version == 1 ? std::string() : " physics=" + std::to_string(version);
}

}  // namespace demcal
