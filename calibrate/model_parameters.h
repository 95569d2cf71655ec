// The model's parameters as one value: the clay, the geogrid, their
// interface, the rib geometry and the optional effects switched on. It is
// what a --params file holds (runs/files/params_file.h reads and writes it) and
// what the calibration's parameter space maps to and from.
#pragma once
#include <string>
#include <vector>

#include "calibrate/parameter_space.h"
#include "kernel/effects/effect.h"
#include "kernel/geogrid.h"
#include "kernel/micro_parameters.h"

namespace demcal {

inline constexpr double kDefaultGridRibRadius = GeogridOptions{}.particle_radius;  // [m]

// Throws, naming `where`, when the geogrid's aperture is not a whole multiple
// of the rib spheres' diameter 2 * rib_radius.
void CheckGridRibRadius(double rib_radius, const std::string& where);

struct ModelParameters {
  MicroParameters clay;
  MicroParameters geogrid = DefaultGeogridParameters();
  // [interface] grid_soil_friction: Coulomb coefficient of soil-grid contacts.
  double grid_soil_friction = 0.5;
  // [geogrid] rib_radius: radius of the spheres the ribs are chained from
  // [m], which sets the ribs' width (the aperture must be a whole multiple of
  // their diameter). Written only when not the default 1 mm, so files and
  // journal keys without it are as before.
  double grid_rib_radius = kDefaultGridRibRadius;
  // [effects.NAME] PARAM = VALUE: effects switched on (e.g. a calibrated
  // pore-fluid modulus), applied before any --effect of the command line.
  std::vector<EffectRequest> effects;
};

// The ModelParameters of the space's current values (effects: see
// EffectsFromSpace; not set here, the callers decide).
ModelParameters ParamsFromSpace(const ParameterSpace& space);
// The effects of the space: every effect.NAME.PARAM away from its neutral
// value, grouped per effect.
std::vector<EffectRequest> EffectsFromSpace(const ParameterSpace& space);
// Sets every parameter of `space` from `params` (start values).
void SpaceFromParams(const ModelParameters& params, ParameterSpace* space);

}  // namespace demcal
