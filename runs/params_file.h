// Reads a --params TOML file of micro-parameters: sections [clay], [geogrid],
// [interface] and [effects.NAME]; keys are the MicroParameterTable names; values are SI numbers or
// strings with units. Unknown sections or keys and out-of-range values are
// errors that name the file, the key and what to do.
#pragma once
#include <string>
#include <vector>

#include "kernel/effects/effect.h"
#include "kernel/geogrid.h"
#include "kernel/micro_parameters.h"

namespace demcal {

inline constexpr double kDefaultGridRibRadius = GeogridOptions{}.particle_radius;  // [m]

// Throws, naming `where`, when the geogrid's aperture is not a whole multiple
// of the rib spheres' diameter 2 * rib_radius.
void CheckGridRibRadius(double rib_radius, const std::string& where);

struct ParamsFile {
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

ParamsFile ReadParamsFile(const std::string& path);
// Same, from TOML text (source names the origin in messages).
ParamsFile ParseParamsToml(const std::string& text, const std::string& source);
// The file that ReadParamsFile reads back to `params`.
std::string FormatParamsToml(const ParamsFile& params);

}  // namespace demcal
