// Numerical wide-width tensile test of a geogrid strip: the first and last
// transverse ribs are clamped and pulled apart at a constant quasi-static
// rate, no soil. Tension per metre width from the clamp reactions.
#pragma once
#include <string>
#include <vector>

#include "contact_state.h"
#include "dem_system.h"
#include "geogrid.h"
#include "specimen.h"

namespace demcal {

struct TensileOptions {
  GeogridOptions grid;
  int ribs = 5;              // longitudinal ribs (width = ribs * aperture)
  int apertures = 10;        // strip length in apertures (200 mm by default)
  double strain_rate = 5.0;  // clamp separation rate / length [1/s]
  double max_strain = 0.30;  // stop here if the strip has not failed
  int record_points = 300;
  SystemOptions system;

  bool IsValid(std::string* error) const;
};

struct TensilePoint {
  double strain = 0;            // clamp separation / initial length
  double tension_kn_per_m = 0;  // clamp reaction / width
  size_t intact_bonds = 0, broken_bonds = 0;
};

struct TensileResult {
  std::vector<TensilePoint> curve;
  double ultimate_tension_kn_per_m = 0;
  double strain_at_ultimate = 0;
  int ribs = 0;
  size_t particles = 0, bonds = 0;
  double length_m = 0, width_m = 0;
  std::vector<BondBreak> breaks;
  uint64_t steps = 0;
  double timestep = 0, wall_time_s = 0;
};

TensileResult RunTensileTest(const MicroParameters& grid, const TensileOptions& options,
                             const ProgressFn& progress = {});

}  // namespace demcal
