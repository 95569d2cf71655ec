// What the contact law and the pair effects read of a pair: its geometry,
// the motion of its bodies at the contact point, and the bodies themselves.
#pragma once
#include <cmath>
#include <cstdint>

#include "vec3.h"

namespace demcal {

// The time step's path through the law is inlined into the pair loop (GCC
// otherwise keeps StepPair out of line: a call and its arguments through
// memory for every pair at every step).
#define DEMCAL_LAW_INLINE [[gnu::always_inline]] inline

// The pair's geometry: d = x_j - x_i, its length, the normal from i to j,
// the overlap, and the arms from each centre to the contact point (the
// middle of the overlap, or of the gap).
struct PairGeometry {
  double dist = 0, overlap = 0;
  Vec3 nrm, arm_i, arm_j;
};
DEMCAL_LAW_INLINE PairGeometry MakePairGeometry(const Vec3& d, double d2, double ri, double rj) {
  PairGeometry g;
  g.dist = std::sqrt(d2);
  g.nrm = (1.0 / g.dist) * d;
  g.overlap = (ri + rj) - g.dist;
  g.arm_i = (ri - 0.5 * g.overlap) * g.nrm;
  g.arm_j = g.arm_i - d;
  return g;
}

// What the pair's bodies do at the contact point: j's velocity relative to
// i's, its normal and tangential parts, and j's spin relative to i's.
struct PairMotion {
  Vec3 vrel, vt, wrel;
  double vn = 0;
};
DEMCAL_LAW_INLINE PairMotion MakePairMotion(const PairGeometry& g, const Vec3& vi, const Vec3& wi,
                                            const Vec3& vj, const Vec3& wj) {
  PairMotion m;
  m.vrel = (vj + Cross(wj, g.arm_j)) - (vi + Cross(wi, g.arm_i));
  m.vn = Dot(m.vrel, g.nrm);
  m.vt = m.vrel - m.vn * g.nrm;
  m.wrel = wj - wi;
  return m;
}

// The bodies a pair joins: radii, masses (the dashpot's) and tags (the bond
// strength scatter's per-pair draw).
struct PairBodies {
  double ri = 0, rj = 0, mi = 0, mj = 0;
  uint32_t tag_i = 0, tag_j = 0;
};

}  // namespace demcal
