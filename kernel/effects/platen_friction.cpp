#include "platen_friction.h"

#include "../physics_model.h"

namespace demcal {

EffectDefinition PlatenFriction::Definition() {
  return {"platen_friction",
          "friction between the specimen ends and the loading platens (end "
          "restraint that barrels the specimen)",
          {{"friction", "-", 0.0, 0.0, 2.0, "platen friction coefficient mu_p", 0.3}},
          [](const std::vector<double>& v, PhysicsModel& model) { model.platen_friction = v[0]; },
          /*geogrid_only=*/false,
          "shear the soil against a plate of the platens' material in a direct-shear box for "
          "mu_p (or repeat a test with lubricated ends, which removes it) and set "
          "[effects.platen_friction] friction in the params file"};
}

}  // namespace demcal
