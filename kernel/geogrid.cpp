#include "geogrid.h"

#include <cmath>
#include <map>
#include <sstream>
#include <stdexcept>

namespace demcal {

bool GeogridOptions::IsValid(std::string* error) const {
  std::ostringstream s;
  const double steps = aperture / (2 * particle_radius);
  if (!(particle_radius > 0 && aperture > 0))
    s << "geogrid aperture and particle radius must be positive";
  else if (std::fabs(steps - std::round(steps)) > 1e-9 || std::round(steps) < 2)
    s << "the geogrid aperture (" << aperture * 1e3 << " mm) must be a whole multiple (>= 2) of "
      << "the particle diameter (" << 2e3 * particle_radius << " mm) so ribs meet at particles";
  else if (!(edge_clearance >= 0))
    s << "edge_clearance must be >= 0";
  if (s.str().empty()) return true;
  if (error) *error = s.str();
  return false;
}

MicroParameters DefaultGeogridParameters(double rib_radius) {
  MicroParameters m;
  m.friction = 0.5;              // Table 5
  m.density = 800;               // Table 5
  m.effective_modulus = 2.45e9;  // contact stiffness of touching rib particles
  m.stiffness_ratio = 1.5;
  // sigma_c = F_rib / (pi R^2) (1 kN / (pi 1 mm^2) for 1 mm ribs); E-bar = sigma_c / 0.13
  // (a chain of bonds of length 2R in series: F = E-bar pi R^2 strain).
  m.bond_tensile_strength = 1000.0 / (M_PI * rib_radius * rib_radius);
  m.bond_effective_modulus = m.bond_tensile_strength / 0.13;
  m.bond_cohesion = m.bond_tensile_strength;
  m.bond_stiffness_ratio = 1.5;
  m.bond_radius_multiplier = 1.0;
  m.moment_contribution = 1.0;
  m.damping = 0.7;
  m.porosity = 0.45;  // unused for the grid
  return m;
}

namespace {
// Adds ribs along x (dir 0) or y (dir 1) at offsets c, particles every 2r,
// sharing particles at junctions.
struct Builder {
  GeogridLayer g;
  std::map<std::pair<long, long>, uint32_t> at;  // lattice site -> particle
  double step;
  uint32_t Site(long i, long j) {
    const auto key = std::make_pair(i, j);
    auto it = at.find(key);
    if (it != at.end()) return it->second;
    const uint32_t k = static_cast<uint32_t>(g.x.size());
    g.x.push_back(i * step);
    g.y.push_back(j * step);
    at[key] = k;
    return k;
  }
  // A rib from lattice index a0 to a1 along `dir` at fixed lattice index c.
  void Rib(int dir, long c, long a0, long a1) {
    if (a1 <= a0) return;
    uint32_t prev = dir == 0 ? Site(a0, c) : Site(c, a0);
    for (long a = a0 + 1; a <= a1; ++a) {
      const uint32_t cur = dir == 0 ? Site(a, c) : Site(c, a);
      g.bonds.push_back({prev, cur});
      prev = cur;
    }
    ++g.ribs;
  }
};
}  // namespace

GeogridLayer BuildGeogridLayer(const GeogridOptions& o, double disc_radius) {
  std::string err;
  if (!o.IsValid(&err)) throw std::invalid_argument(err);
  Builder b;
  b.step = 2 * o.particle_radius;
  const long per = std::lround(o.aperture / b.step);
  // Ribs through the centre and every aperture out to the disc edge; particle
  // centres stay a radius inside the disc.
  const double rmax = disc_radius - o.particle_radius;
  if (rmax <= 0) throw std::invalid_argument("the geogrid disc is smaller than one particle");
  for (int dir = 0; dir < 2; ++dir)
    for (long k = -static_cast<long>(rmax / o.aperture); k * o.aperture <= rmax; ++k) {
      const double c = k * o.aperture;
      const double half = std::sqrt(std::max(0.0, rmax * rmax - c * c));
      const long n = static_cast<long>(std::floor(half / b.step + 1e-9));
      b.Rib(dir, k * per, -n, n);
    }
  b.g.disc_radius = disc_radius;
  return b.g;
}

std::vector<double> GeogridLayerHeights(int layers, double z_bottom, double height) {
  std::vector<double> z;
  for (int k = 1; k <= layers; ++k) z.push_back(z_bottom + height * k / (layers + 1));
  return z;
}

GeogridStrip BuildGeogridStrip(const GeogridOptions& o, int ribs, int apertures) {
  std::string err;
  if (!o.IsValid(&err)) throw std::invalid_argument(err);
  if (ribs < 1 || apertures < 1)
    throw std::invalid_argument("a tensile strip needs at least one rib and one aperture");
  Builder b;
  b.step = 2 * o.particle_radius;
  const long per = std::lround(o.aperture / b.step);
  const long nx = per * apertures;
  // Longitudinal ribs along x at y = 0, a, 2a, ...; transverse ribs at every
  // aperture along x, spanning the longitudinal ribs.
  for (int r = 0; r < ribs; ++r) b.Rib(0, r * per, 0, nx);
  if (ribs > 1)
    for (int t = 0; t <= apertures; ++t) b.Rib(1, t * per, 0, (ribs - 1) * per);
  GeogridStrip s;
  s.grid = b.g;
  s.length = nx * b.step;
  s.width = ribs * o.aperture;
  s.clamp_left.assign(s.grid.x.size(), 0);
  s.clamp_right.assign(s.grid.x.size(), 0);
  for (size_t i = 0; i < s.grid.x.size(); ++i) {
    if (s.grid.x[i] < 0.5 * b.step) s.clamp_left[i] = 1;
    if (s.grid.x[i] > s.length - 0.5 * b.step) s.clamp_right[i] = 1;
  }
  return s;
}

}  // namespace demcal
