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
// create or destroy stored elastic energy. The projection p = v - (v.n) n has
// |p|^2 = |v|^2 (1 - s), s = (v.n)^2 / |v|^2, so the factor is 1/sqrt(1 - s);
// a contact turns little in one step (s ~ 1e-8), where 1 + s/2 + 3s^2/8 is
// that factor to rounding (the next term, 5s^3/16, is < 4e-16 for s <= 1e-5)
// and saves a root for every history vector of every contact at every step.
inline Vec3 RotateIntoPlane(Vec3 v, Vec3 n) {
  const double old2 = Dot(v, v);
  if (old2 == 0.0) return v;
  const double c = Dot(v, n);
  const Vec3 p = v - c * n;
  const double s = (c * c) / old2;
  if (s <= 1e-5) return (1.0 + s * (0.5 + 0.375 * s)) * p;
  const double new2 = Dot(p, p);
  if (new2 == 0.0) return Vec3{};
  return std::sqrt(old2 / new2) * p;
}

}  // namespace demcal
