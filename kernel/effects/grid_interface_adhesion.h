// Grid-soil adhesion: parallel bonds between the geogrid and the soil
// particles that touch it after consolidation-seating (the clay sticks to
// and fills the apertures of the grid; without it a grid layer is an
// unbonded frictional plane in bonded clay). The bonds use the clay's bond
// modulus (or `bond_modulus` when given) and stiffness ratio, and the clay's
// strengths times `strength_ratio`; strength_ratio 0 (neutral) installs none.
#pragma once
#include "effect_definition.h"

namespace demcal {

struct GridInterfaceAdhesion {
  static EffectDefinition Definition();
};

// True when the model bonds soil-grid pairs (the triaxial test then
// installs them next to the soil-soil bonds).
bool GridInterfaceBonded(const PhysicsModel& model);

}  // namespace demcal
