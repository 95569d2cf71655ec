// Small systems for analytic tests: particles in free space (walls far away).
#pragma once
#include <cmath>

#include "kernel/dem_system.h"

namespace demcal::testing {

inline CylinderCell FarWalls() {
  CylinderCell c;
  c.bottom.position = -1;
  c.top.position = 1;
  c.side.position = 1;
  return c;
}

inline MicroParameters Material(double modulus = 1e6, double friction = 0.5) {
  MicroParameters m;
  m.effective_modulus = modulus;
  m.friction = friction;
  m.damping = 0;
  m.density = 2650;
  return m;
}

inline size_t IndexOf(const DemSystem& s, uint32_t tag) {
  const auto& t = s.particles().tag;
  for (size_t i = 0; i < t.size(); ++i)
    if (t[i] == tag) return i;
  return SIZE_MAX;
}

// Two spheres on the x axis, centres d apart, both velocity-prescribed
// (fixed) unless free is set.
inline DemSystem TwoSpheres(double r1, double r2, double d, const PhysicsModel& model,
                            bool free = false, double dt = 0) {
  ParticleData p;
  p.Add(0, 0, 0, r1, 2650);
  p.Add(d, 0, 0, r2, 2650);
  if (!free) p.fixed[0] = p.fixed[1] = 1;
  SystemOptions o;
  o.timestep = dt;
  return DemSystem(std::move(p), model, FarWalls(), o);
}

}  // namespace demcal::testing
