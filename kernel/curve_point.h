// One recorded point of a triaxial test's loading stage: what the curve
// files hold, and what boundary effects record (effects/loading_boundary.h).
#pragma once
#include <cstddef>
#include <cstdint>
#include <vector>

namespace demcal {

struct CurvePoint {
  double axial_strain = 0;       // compression positive
  double deviator_stress = 0;    // q = sigma_a - sigma_r [Pa]
  double volumetric_strain = 0;  // compression positive
  double confining_stress = 0;   // measured sigma_r [Pa]
  double axial_stress = 0;       // [Pa]
  double membrane_stress = 0;    // effect membrane_restraint: radial stress it adds [Pa]
  double pore_pressure = 0;      // effect undrained_pore_pressure: u [Pa]
  double coordination_number = 0;
  size_t intact_bonds = 0;
  size_t broken_bonds = 0;
  double porosity = 0;
  double inertial_number = 0;
  double time = 0;  // [s] since loading began
  uint64_t step = 0;
  // Geogrid rib tension (bond normal force / aperture, tension positive).
  double grid_max_tension = 0;                                // over all layers [N/m]
  double grid_mean_tension = 0;                               // [N/m]
  std::vector<double> layer_max_tension, layer_mean_tension;  // per layer [N/m]
  std::vector<size_t> layer_broken_bonds;
  // Measuring spheres, in the order of TriaxialOptions::measuring_spheres.
  std::vector<double> sphere_porosity, sphere_coordination;
  std::vector<size_t> sphere_particles;
};

}  // namespace demcal
