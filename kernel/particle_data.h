// Per-particle properties as structure-of-arrays (HOOMD-blue's ParticleData
// layout): each loop touches only the arrays it needs.
#pragma once
#include <cstddef>
#include <cstdint>
#include <vector>

#include "vec3.h"

namespace demcal {

// Particle groups; each pair of groups has its own interaction parameters.
enum class Group : uint8_t { kSoil = 0, kGrid = 1 };
constexpr int kNumGroups = 2;

struct ParticleData {
  std::vector<double> x, y, z;     // position [m]
  std::vector<double> vx, vy, vz;  // velocity [m/s]
  std::vector<double> wx, wy, wz;  // angular velocity [rad/s]
  std::vector<double> fx, fy, fz;  // force of this step [N]
  std::vector<double> tx, ty, tz;  // torque of this step [N m]
  std::vector<double> radius;      // [m]
  std::vector<double> mass;        // inertial mass [kg] (after density scaling)
  std::vector<double> inertia;     // moment of inertia [kg m^2]
  std::vector<double> x0, y0, z0;  // positions at the last neighbour rebuild
  std::vector<uint8_t> group;      // Group
  std::vector<uint8_t> fixed;      // 1: velocity prescribed, forces ignored
  std::vector<uint32_t> tag;       // stable identity across reordering
  // Shear-force history of the contacts with the bottom and top platens
  // (used only when the platens have friction).
  std::vector<Vec3> shear_bottom, shear_top;

  size_t size() const { return x.size(); }
  void Resize(size_t n);
  // Appends one particle at rest. Mass and inertia follow from the density.
  void Add(double px, double py, double pz, double r, double density, Group g = Group::kSoil);
  // Reorders every array by perm (new index k holds old particle perm[k]).
  void Permute(const std::vector<uint32_t>& perm, std::vector<double>& scratch,
               std::vector<uint8_t>& scratch8, std::vector<uint32_t>& scratch32);
};

}  // namespace demcal
