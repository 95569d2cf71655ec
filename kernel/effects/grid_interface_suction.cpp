#include "grid_interface_suction.h"

#include "../physics_model.h"

namespace demcal {

EffectDefinition GridInterfaceSuction::Definition() {
  return {"grid_interface_suction",
          "capillary attraction between the geogrid and near soil particles (interface adhesion "
          "that does not grow with confinement): F = s pi min(R)^2 up to a gap of 0.05 min(R)",
          {{"suction", "Pa", 0.0, 0.0, 1e6,
            "matric suction s over the grid-soil menisci; 0 = none (soil-soil suction is "
            "suction_cohesion's)",
            5e4}},
          [](const std::vector<double>& v, PhysicsModel& model) {
            const int s = static_cast<int>(Group::kSoil), g = static_cast<int>(Group::kGrid);
            Coeffs<GridInterfaceSuction>(model.pair[s][g]).suction = v[0];
            Coeffs<GridInterfaceSuction>(model.pair[g][s]).suction = v[0];
          },
          /*geogrid_only=*/true,
          /*direct_measurement=*/""};
}

}  // namespace demcal
