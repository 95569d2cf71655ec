#include "measuring_sphere.h"

#include <algorithm>
#include <cmath>

namespace demcal {

double SphereIntersectionVolume(double a, double b, double d) {
  if (d >= a + b) return 0.0;
  const double rmin = std::min(a, b);
  if (d <= std::fabs(a - b)) return 4.0 / 3.0 * M_PI * rmin * rmin * rmin;
  // Two spherical caps (the lens).
  const double s = a + b - d;
  return M_PI * s * s * (d * d + 2 * d * (a + b) - 3 * (a - b) * (a - b)) / (12 * d);
}

std::vector<MeasuringSphereSpec> DefaultMeasuringSpheres() {
  std::vector<MeasuringSphereSpec> s(4);
  const double h[4] = {7.0 / 8, 5.0 / 8, 3.0 / 8, 1.0 / 8};
  for (int k = 0; k < 4; ++k) s[k].height_fraction = h[k];
  return s;
}

std::vector<MeasuringSample> MeasureSpheres(const DemSystem& sys,
                                            const std::vector<MeasuringSphereSpec>& spheres) {
  const ParticleData& p = sys.particles();
  const CylinderCell& c = sys.cell();
  // Contacts per particle.
  std::vector<int> contacts(p.size(), 0);
  const NeighborList& nl = sys.pairs();
  for (size_t k = 0; k < nl.pairs(); ++k)
    if (nl.flags[k] & (kTouching | kBonded)) {
      ++contacts[nl.row_of[k]];
      ++contacts[nl.col[k]];
    }
  std::vector<MeasuringSample> out;
  for (const MeasuringSphereSpec& s : spheres) {
    const double cz = c.bottom.position + s.height_fraction * c.Height();
    double solid = 0;
    MeasuringSample m;
    for (size_t i = 0; i < p.size(); ++i) {
      const double dx = p.x[i] - s.x, dy = p.y[i] - s.y, dz = p.z[i] - cz;
      const double d = std::sqrt(dx * dx + dy * dy + dz * dz);
      if (d >= s.radius + p.radius[i]) continue;
      solid += SphereIntersectionVolume(s.radius, p.radius[i], d);
      if (d < s.radius && p.group[i] == static_cast<uint8_t>(Group::kSoil)) {
        ++m.particles;
        m.contacts += contacts[i];
      }
    }
    const double v = 4.0 / 3.0 * M_PI * s.radius * s.radius * s.radius;
    m.porosity = 1.0 - solid / v;
    m.coordination = m.particles ? static_cast<double>(m.contacts) / m.particles : 0.0;
    out.push_back(m);
  }
  return out;
}

}  // namespace demcal
