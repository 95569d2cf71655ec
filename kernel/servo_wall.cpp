#include "servo_wall.h"

#include <algorithm>
#include <cmath>

namespace demcal {

double CylinderCell::Volume() const { return M_PI * Radius() * Radius() * Height(); }

double CylinderCell::AxialStress() const {
  return 0.5 * (bottom.force + top.force) / (M_PI * Radius() * Radius());
}

double CylinderCell::RadialStress() const {
  return side.force / (2.0 * M_PI * Radius() * Height());
}

double ServoSpeed(double force, double target_force, double stiffness, int contacts, double dt,
                  const ServoOptions& o) {
  if (contacts < o.min_contacts || stiffness <= 0.0) {
    // Nothing to push against yet: close in at full speed.
    return force > target_force ? o.max_speed : -o.max_speed;
  }
  const double v = o.alpha * (force - target_force) / (stiffness * dt);
  return std::clamp(v, -o.max_speed, o.max_speed);
}

void CylinderCell::Advance(double dt) {
  const double area_platen = M_PI * Radius() * Radius();
  const double area_side = 2.0 * M_PI * Radius() * Height();
  if (bottom.mode == WallMode::kServo)  // outward = -z
    bottom.velocity = -ServoSpeed(bottom.force, bottom.target_stress * area_platen,
                                  bottom.stiffness, bottom.contacts, dt, servo);
  if (top.mode == WallMode::kServo)  // outward = +z
    top.velocity = ServoSpeed(top.force, top.target_stress * area_platen, top.stiffness,
                              top.contacts, dt, servo);
  if (side.mode == WallMode::kServo)
    side.velocity = ServoSpeed(side.force, side.target_stress * area_side, side.stiffness,
                               side.contacts, dt, servo);
  for (Wall* w : {&bottom, &top, &side}) {
    if (w->mode == WallMode::kFixed) w->velocity = 0;
    w->position += w->velocity * dt;
  }
}

}  // namespace demcal
