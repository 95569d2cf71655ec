// Suction cohesion: water menisci between near particles of moist clay pull
// them together. Soil-soil pairs closer than a gap of
// kSuctionGapRatio x min(R1, R2) (touching or not) attract with
// F = s pi min(R1, R2)^2, s the matric suction acting over the meniscus.
// Neutral s = 0.
#pragma once
#include <algorithm>
#include <cmath>

#include "effect.h"

namespace demcal {

// Menisci break beyond this gap over the smaller radius (inside the
// neighbour list's skin of 0.4 min R, so no pair in range is missed).
constexpr double kSuctionGapRatio = 0.05;

EffectDefinition SuctionCohesionDefinition();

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

}  // namespace demcal
