// Minimal 3-vector used inside the contact evaluators. Plain struct so the
// compiler keeps it in registers; particle storage itself is structure-of-arrays.
#pragma once
#include <cmath>

namespace demcal {

struct Vec3 {
  double x = 0, y = 0, z = 0;
};

inline Vec3 operator+(Vec3 a, Vec3 b) { return {a.x + b.x, a.y + b.y, a.z + b.z}; }
inline Vec3 operator-(Vec3 a, Vec3 b) { return {a.x - b.x, a.y - b.y, a.z - b.z}; }
inline Vec3 operator-(Vec3 a) { return {-a.x, -a.y, -a.z}; }
inline Vec3 operator*(double s, Vec3 a) { return {s * a.x, s * a.y, s * a.z}; }
inline Vec3& operator+=(Vec3& a, Vec3 b) {
  a.x += b.x;
  a.y += b.y;
  a.z += b.z;
  return a;
}
inline Vec3& operator-=(Vec3& a, Vec3 b) {
  a.x -= b.x;
  a.y -= b.y;
  a.z -= b.z;
  return a;
}
inline double Dot(Vec3 a, Vec3 b) { return a.x * b.x + a.y * b.y + a.z * b.z; }
inline Vec3 Cross(Vec3 a, Vec3 b) {
  return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x};
}
inline double Norm(Vec3 a) { return std::sqrt(Dot(a, a)); }

// Keeps a history vector (shear force, moment) in the current tangent plane
// while preserving its magnitude, so rigid rotation of a contact does not
// create or destroy stored elastic energy.
inline Vec3 RotateIntoPlane(Vec3 v, Vec3 n) {
  const double old2 = Dot(v, v);
  if (old2 == 0.0) return v;
  Vec3 p = v - Dot(v, n) * n;
  const double new2 = Dot(p, p);
  if (new2 == 0.0) return Vec3{};
  return std::sqrt(old2 / new2) * p;
}

}  // namespace demcal
