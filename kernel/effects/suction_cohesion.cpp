#include "suction_cohesion.h"

#include "../physics_model.h"

namespace demcal {

EffectDefinition SuctionCohesion::Definition() {
  return {
      "suction_cohesion",
      "capillary attraction between near soil particles of moist clay: F = s pi min(R)^2 "
      "up to a gap of 0.05 min(R)",
      {{"suction", "Pa", 0.0, 0.0, 1e6, "matric suction s acting over the meniscus; 0 = dry", 2e4}},
      [](const std::vector<double>& v, PhysicsModel& model) {
        const int s = static_cast<int>(Group::kSoil);
        Coeffs<SuctionCohesion>(model.pair[s][s]).suction = v[0];
      },
      /*geogrid_only=*/false,
      "measure the specimens' matric suction on a trimming (filter paper, ASTM D5298, or a "
      "tensiometer) and set [effects.suction_cohesion] suction in the params file"};
}

}  // namespace demcal
