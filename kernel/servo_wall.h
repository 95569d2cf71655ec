// The triaxial cell's rigid boundaries: bottom and top platens (planes normal
// to z) and a cylindrical side wall about the z axis. The seed study makes its
// side wall 1.2 times the specimen height so particles cannot leave past its
// ends; here the side wall is unbounded in z, which is the same thing since
// every particle stays between the platens. Each is fixed, driven at
// a prescribed velocity, or servo-controlled to a target stress (PFC's servo:
// v = G (F_measured - F_target), G = alpha / (K_c dt), speed-capped).
#pragma once

namespace demcal {

enum class WallMode { kFixed, kVelocity, kServo };

struct Wall {
  double position = 0;  // z of a platen, or the cylinder radius [m]
  double velocity = 0;  // along +z for platens, outward for the cylinder [m/s]
  WallMode mode = WallMode::kFixed;
  double target_stress = 0;  // for kServo [Pa], compression positive
  // Measured in the last step:
  double force = 0;      // total normal force the particles push with [N]
  double stiffness = 0;  // sum of normal stiffnesses of its contacts [N/m]
  int contacts = 0;
};

struct ServoOptions {
  double alpha = 0.8;       // relaxation factor of the servo (0, 1]
  double max_speed = 0.05;  // speed cap [m/s] (the triaxial driver may set it)
  // Below this many wall contacts the servo moves at max_speed toward the
  // specimen instead of trusting a near-zero K_c.
  int min_contacts = 1;
};

struct CylinderCell {
  Wall bottom, top, side;
  ServoOptions servo;

  double Height() const { return top.position - bottom.position; }
  double Radius() const { return side.position; }
  double Volume() const;
  // Mean of the platen stresses, and the side-wall stress [Pa].
  double AxialStress() const;
  double RadialStress() const;
  // Sets servo velocities from the forces measured in the last step, then
  // moves every non-fixed wall by velocity * dt.
  void Advance(double dt);
};

// Outward servo speed for a wall whose contacts push with `force` and have
// total stiffness `stiffness`, to reach `target_force`.
double ServoSpeed(double force, double target_force, double stiffness, int contacts, double dt,
                  const ServoOptions& o);

}  // namespace demcal
