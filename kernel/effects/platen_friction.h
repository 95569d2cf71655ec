// Platen friction: the loading platens grip the specimen ends (the default
// platens are frictionless). Contacts with the platens get the linear shear
// spring ks = kn/kappa* and Coulomb slip at mu_p Fn, evaluated with
// EvaluateLinearContact in the wall loop.
#pragma once
#include "effect_definition.h"

namespace demcal {

// Sets the wall law's platen friction coefficient (PhysicsModel).
struct PlatenFriction {
  static EffectDefinition Definition();
};

}  // namespace demcal
