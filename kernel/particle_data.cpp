#include "particle_data.h"

#include <cmath>

namespace demcal {

void ParticleData::Resize(size_t n) {
  for (auto* v : {&x,  &y,  &z,  &vx, &vy,     &vz,   &wx,      &wy, &wz, &fx, &fy,
                  &fz, &tx, &ty, &tz, &radius, &mass, &inertia, &x0, &y0, &z0})
    v->resize(n, 0.0);
  group.resize(n, 0);
  fixed.resize(n, 0);
  tag.resize(n, 0);
  shear_bottom.resize(n);
  shear_top.resize(n);
}

void ParticleData::Add(double px, double py, double pz, double r, double density, Group g) {
  const size_t i = size();
  Resize(i + 1);
  x[i] = px;
  y[i] = py;
  z[i] = pz;
  x0[i] = px;
  y0[i] = py;
  z0[i] = pz;
  radius[i] = r;
  mass[i] = density * 4.0 / 3.0 * M_PI * r * r * r;
  inertia[i] = 0.4 * mass[i] * r * r;
  group[i] = static_cast<uint8_t>(g);
  tag[i] = static_cast<uint32_t>(i);
}

void ParticleData::Permute(const std::vector<uint32_t>& perm, std::vector<double>& scratch,
                           std::vector<uint8_t>& scratch8, std::vector<uint32_t>& scratch32) {
  const size_t n = size();
  scratch.resize(n);
  for (auto* v : {&x,  &y,  &z,  &vx, &vy,     &vz,   &wx,      &wy, &wz, &fx, &fy,
                  &fz, &tx, &ty, &tz, &radius, &mass, &inertia, &x0, &y0, &z0}) {
    for (size_t k = 0; k < n; ++k) scratch[k] = (*v)[perm[k]];
    v->swap(scratch);
  }
  scratch8.resize(n);
  for (auto* v : {&group, &fixed}) {
    for (size_t k = 0; k < n; ++k) scratch8[k] = (*v)[perm[k]];
    v->swap(scratch8);
  }
  scratch32.resize(n);
  for (size_t k = 0; k < n; ++k) scratch32[k] = tag[perm[k]];
  tag.swap(scratch32);
  std::vector<Vec3> sv(n);
  for (auto* v : {&shear_bottom, &shear_top}) {
    for (size_t k = 0; k < n; ++k) sv[k] = (*v)[perm[k]];
    v->swap(sv);
  }
}

}  // namespace demcal
