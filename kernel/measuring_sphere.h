// Measuring spheres (PFC's "measure" logic): local porosity from the exact
// volume of every particle inside the sphere (sphere-sphere lens), and the
// coordination number of the soil particles whose centres lie inside.
#pragma once
#include <vector>

#include "dem_system.h"

namespace demcal {

// Volume of the intersection of spheres of radii a and b, centres d apart.
double SphereIntersectionVolume(double a, double b, double d);

struct MeasuringSphereSpec {
  // Centre on the specimen axis at this fraction of the platen distance above
  // the bottom platen (it moves with the specimen), plus an offset in x, y.
  double height_fraction = 0.5;
  double x = 0, y = 0;
  double radius = 12e-3;  // [m]
};

// The seed study's four 24 mm spheres, numbered 1-4 from top to bottom, one
// in each soil layer between the three grids of Figure 12 (heights 7/8, 5/8,
// 3/8 and 1/8 of the specimen); the same for every layer count.
std::vector<MeasuringSphereSpec> DefaultMeasuringSpheres();

struct MeasuringSample {
  double porosity = 0;      // pore volume / sphere volume
  double coordination = 0;  // contacts per soil particle with its centre inside
  size_t particles = 0;     // soil particles with centres inside
  size_t contacts = 0;      // their contacts (touching or bonded), each counted per end
};

// Samples every sphere on the current state of `sys`.
std::vector<MeasuringSample> MeasureSpheres(const DemSystem& sys,
                                            const std::vector<MeasuringSphereSpec>& spheres);

}  // namespace demcal
