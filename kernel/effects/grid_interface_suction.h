// Grid-soil suction: water menisci between the geogrid's ribs and the moist
// clay near them pull the two together, F = s pi min(R)^2 up to the gap of
// suction_cohesion (kSuctionGapRatio x min R). With the interface's friction
// this gives the grid a shear resistance that does not grow with the
// confining stress (the adhesion c_a of a clay-geosynthetic interface),
// where friction alone makes the reinforcement gain proportional to it.
// Neutral s = 0.
#pragma once
#include "suction_cohesion.h"

namespace demcal {

struct GridInterfaceSuction : MeniscusEffect<GridInterfaceSuction> {
  static EffectDefinition Definition();
};

}  // namespace demcal
