// Mohr-Coulomb strength from the peak Mohr circles of the tests of one layer
// count, the reinforcement coefficient R (the seed study's Eq. 3), and the
// equivalent confining pressure of the reinforcement (its Eqs. 1-2).
#pragma once
#include <string>
#include <vector>

#include "objectives/lab_data.h"

namespace demcal {

struct MohrCircle {
  double sigma3_kpa = 0, sigma1_kpa = 0;  // at the peak
  double Center() const { return 0.5 * (sigma1_kpa + sigma3_kpa); }
  double Radius() const { return 0.5 * (sigma1_kpa - sigma3_kpa); }
};

struct MohrCoulombFit {
  int layers = 0;
  std::vector<MohrCircle> circles;
  double c_kpa = 0, phi_deg = 0;
};

// Least-squares envelope: the radius t = (s1 - s3)/2 regressed on the centre
// s = (s1 + s3)/2 gives t = c cos(phi) + s sin(phi); with two or more
// circles (c and phi NaN with one). The peak of each test is its largest
// deviator. Circles that give sin(phi) outside (0, 1) throw
// std::invalid_argument, or, when `skipped` is given, leave c and phi NaN
// with a note there.
std::vector<MohrCoulombFit> FitMohrCoulomb(const LabData& lab,
                                           std::vector<std::string>* skipped = nullptr);

struct ReinforcementRow {
  int layers = 0;
  double sigma3_kpa = 0;
  double r = 0;  // q_f(reinforced) / q_f(plain), Eq. 3
  // Equivalent confinement: the rise of sigma3 that lifts the plain soil's
  // peak sigma1 to the reinforced one on the plain envelope,
  // delta_sigma3 = (sigma1f_R - sigma1f_0) / tan^2(45 + phi0/2) (Eq. 1),
  // and the rib tension it implies, T_s = delta_sigma3 * spacing (Eq. 2).
  double delta_sigma3_kpa = 0;
  double spacing_m = 0;  // H / (layers + 1)
  double tension_kn_per_m = 0;
};

// R for each test with a plain-soil test (layers 0) at its sigma3 (plain
// tests give R = 1); the equivalent confinement also needs the plain
// envelope (phi from two or more plain tests), NaN without it. A test
// without its plain partner, or a missing envelope, throws
// std::invalid_argument naming it, or, when `skipped` is given, is noted
// there (the test left out, or its delta_sigma3 and T_s NaN).
std::vector<ReinforcementRow> ReinforcementEffect(const LabData& lab,
                                                  const std::vector<MohrCoulombFit>& mc,
                                                  double specimen_height_m = 0.125,
                                                  std::vector<std::string>* skipped = nullptr);

}  // namespace demcal
