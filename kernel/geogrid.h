// The PET50-50 geogrid as bonded particles: a biaxial grid of ribs on a
// square aperture, each rib a chain of touching spheres joined by parallel
// bonds, cut to a disc a little smaller than the specimen (the seed study's
// Figure 1), and the wide-width tensile test of a grid strip.
#pragma once
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "micro_parameters.h"

namespace demcal {

struct GeogridOptions {
  double aperture = 20e-3;        // rib spacing, centre to centre [m]
  double particle_radius = 1e-3;  // [m]
  double edge_clearance = 2e-3;   // disc radius = specimen radius - this [m]

  bool IsValid(std::string* error) const;
};

// Micro-parameters of the grid's bonded particles. The defaults make a rib
// carry 1 kN (50 kN/m at 20 mm spacing) at 13% elongation; the derivation
// and why they differ from the seed's Table 5 is in docs/geogrid.md. The
// bond strengths and modulus scale as 1 / rib_radius^2 (same rib force).
MicroParameters DefaultGeogridParameters(double rib_radius = 1e-3);

// One grid layer in its own plane (z = 0), centred on the axis.
struct GeogridLayer {
  std::vector<double> x, y;                          // particle centres [m]
  std::vector<std::pair<uint32_t, uint32_t>> bonds;  // neighbours along ribs
  int ribs = 0;                                      // ribs in x and y together
  double disc_radius = 0;
};

GeogridLayer BuildGeogridLayer(const GeogridOptions& options, double disc_radius);

// Heights of `layers` layers at equal spacing in a specimen from z_bottom of
// height h: H/2; H/3, 2H/3; H/4, H/2, 3H/4; ...
std::vector<double> GeogridLayerHeights(int layers, double z_bottom, double height);

// A wide-width tensile strip: `ribs` longitudinal ribs along x, `length`
// long, with transverse ribs every aperture. clamp_left/right mark the
// particles of the first and last transverse rib, which the test drives.
struct GeogridStrip {
  GeogridLayer grid;
  std::vector<uint8_t> clamp_left, clamp_right;
  double length = 0, width = 0;  // clamp-to-clamp length, ribs * aperture [m]
};
GeogridStrip BuildGeogridStrip(const GeogridOptions& options, int ribs, int apertures);

}  // namespace demcal
