#include "platen_friction.h"

#include "../physics_model.h"

namespace demcal {

EffectDefinition PlatenFriction::Definition() {
  return {"platen_friction",
          "friction between the specimen ends and the loading platens (end "
          "restraint that barrels the specimen)",
          {{"friction", "-", 0.0, 0.0, 2.0, "platen friction coefficient mu_p", 0.3}},
          [](const std::vector<double>& v, PhysicsModel& model) { model.platen_friction = v[0]; }};
}

}  // namespace demcal
