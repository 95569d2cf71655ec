// Suction cohesion: water menisci between near particles of moist clay pull
// them together. Soil-soil pairs closer than a gap of
// kSuctionGapRatio x min(R1, R2) (touching or not) attract with
// F = s pi min(R1, R2)^2, s the matric suction acting over the meniscus.
// Neutral s = 0.
#pragma once
#include <algorithm>
#include <cmath>

#include "../pair_kinematics.h"
#include "effect_definition.h"
#include "pair_effect.h"

namespace demcal {

// Menisci break beyond this gap over the smaller radius (inside the
// neighbour list's skin of 0.4 min R, so no pair in range is missed).
constexpr double kSuctionGapRatio = 0.05;

// Attractive force [N] between spheres of radii ri, rj at surface gap `gap`
// (negative when overlapping) under suction s [Pa].
inline double SuctionForce(double s, double ri, double rj, double gap) {
  const double r = std::min(ri, rj);
  return gap <= kSuctionGapRatio * r ? s * M_PI * r * r : 0.0;
}
// Its potential [J]: the work the attraction does as the gap closes from the
// meniscus' reach to `gap` (F constant inside the reach), negative.
inline double SuctionPotential(double s, double ri, double rj, double gap) {
  const double reach = kSuctionGapRatio * std::min(ri, rj);
  return gap <= reach ? -SuctionForce(s, ri, rj, gap) * (reach - gap) : 0.0;
}

// The menisci as a pair effect; grid_interface_suction uses the same law on
// soil-grid pairs.
template <class Tag>
struct MeniscusEffect : PairEffectHooks {
  struct Params {
    double suction = 0;  // s [Pa]
  };
  static bool Active(const Params& p) { return p.suction > 0; }

  static constexpr bool kReach = true;
  static double Reach(const Params&, double ri, double rj) {
    return kSuctionGapRatio * std::min(ri, rj);
  }
  DEMCAL_LAW_INLINE static double PairTension(const Params& p, const PairBodies& b,
                                              double overlap) {
    return SuctionForce(p.suction, b.ri, b.rj, -overlap);
  }
  static double PairPotential(const Params& p, double ri, double rj, double overlap) {
    return SuctionPotential(p.suction, ri, rj, -overlap);
  }
};

struct SuctionCohesion : MeniscusEffect<SuctionCohesion> {
  static EffectDefinition Definition();
};

}  // namespace demcal
