// Specimen geometry and packing generation: a polydisperse assembly of
// spheres in the cylinder cell, brought to a low isotropic seating stress so
// that bonds can be installed on real contacts.
#pragma once
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "micro_parameters.h"

namespace demcal {

// Limits of a specimen (SpecimenGeometry, PackingOptions): refused below
// kMinDiameterRatio largest particles across or kMinParticles particles;
// warned below the triaxial standards' ratio (ASTM D4767, D7181: the largest
// particle under 1/6 of the diameter) and above kLoosePorosity (the packing
// seats at about kSeatedPorosity, measured at scale 4, so fewer particles
// make a smaller specimen).
inline constexpr double kMinDiameterRatio = 3, kAstmDiameterRatio = 6;
inline constexpr double kMinParticles = 100;
inline constexpr double kSeatedPorosity = 0.38, kLoosePorosity = 0.48;

struct SpecimenGeometry {
  double diameter = 61.8e-3;   // [m]
  double height = 125e-3;      // [m]
  double radius_min = 0.4e-3;  // [m], before scaling
  double radius_max = 1.8e-3;  // [m], before scaling
  // Multiplies every radius: scale 3 gives about 1/27 of the particles.
  double scale = 1.0;

  bool IsValid(std::string* error) const;
  // Specimen diameter over the largest particle's diameter.
  double DiameterRatio() const;
  // Particles expected for a given porosity (uniform radius distribution).
  double ExpectedParticles(double porosity) const;
};

struct PackingOptions {
  SpecimenGeometry geometry;
  double porosity = 0.45;            // sets the particle count [-]
  double density = 2650;             // [kg/m^3]
  double effective_modulus = 4.4e6;  // contact modulus while packing [Pa]
  double stiffness_ratio = 1.5;
  double friction = 0.3;         // friction while seating [-]
  double seating_stress = 10e3;  // isotropic stress at the end [Pa]
  double tolerance = 0.02;       // on the seating stress (relative)
  double max_unbalanced = 0.01;  // equilibrium criterion
  int growth_steps = 4000;       // radius-expansion steps
  uint64_t max_steps = 400000;
  uint64_t seed = 1;
  int threads = 1;

  bool IsValid(std::string* error) const;
  // What is admissible but unlike the study's specimen (one line each).
  std::vector<std::string> Warnings() const;
  // A text that identifies the packing this produces (for caching).
  std::string Key() const;
};

struct Packing {
  std::vector<double> x, y, z, radius;  // [m]
  double cell_height = 0;               // platen distance after seating [m]
  double cell_radius = 0;               // side wall radius after seating [m]
  double z_bottom = 0;                  // bottom platen position [m]
  double porosity = 0;                  // after seating
  uint64_t steps = 0;                   // DEM steps spent
  double wall_time_s = 0;
  size_t size() const { return x.size(); }
};

struct StageProgress {
  std::string stage;
  double fraction = 0;  // 0..1, estimated
  std::string detail;
};
using ProgressFn = std::function<void(const StageProgress&)>;

class DemSystem;
// `each_step`, when set, sees the system after every step (checks in tests).
Packing GeneratePacking(const PackingOptions& options, const ProgressFn& progress = {},
                        const std::function<void(const DemSystem&)>& each_step = {});

// Deterministic uniform double in [0, 1) from a 64-bit state (splitmix64),
// identical on every platform and standard library.
class SplitMix64 {
 public:
  explicit SplitMix64(uint64_t seed) : s_(seed) {}
  uint64_t Next() {
    uint64_t z = (s_ += 0x9e3779b97f4a7c15ull);
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
    return z ^ (z >> 31);
  }
  double Uniform() { return (Next() >> 11) * (1.0 / 9007199254740992.0); }

 private:
  uint64_t s_;
};

}  // namespace demcal
