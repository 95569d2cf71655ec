// The Duncan-Chang model as a tangent-modulus ODE, integrated with SUNDIALS
// CVODE along a stress path:
//   dq/de = E_t(q, s3) = (1 - R_f (1 - sin phi) q / (2 c cos phi + 2 s3 sin phi))^2
//                        * K P_a (s3/P_a)^n
// At constant s3 it is the closed-form hyperbola of Eq. 6; with s3 varying
// along the strain path (membrane restraint, pore pressure) it is the fast
// continuum surrogate the calibration and the diagnosis use. Strain in
// percent, stresses in kPa, as in the study's Table 4.
#pragma once
#include <functional>
#include <string>
#include <vector>

namespace demcal {

struct DuncanChangParameters {
  double k = 0, n = 0, rf = 0;    // Table 4
  double c_kpa = 0, phi_deg = 0;  // Mohr-Coulomb failure
  double pa_kpa = 101.4;

  bool IsValid(std::string* error) const;
  // Failure deviator at confining stress s3.
  double FailureDeviator(double sigma3_kpa) const;
  double TangentModulus(double q_kpa, double sigma3_kpa) const;
};

struct OdeOptions {
  double relative_tolerance = 1e-10;
  double absolute_tolerance = 1e-10;  // [kPa]
  long max_steps = 100000;
};

// q at each strain of `strain_percent` (ascending, from >= 0; q = 0 at 0),
// with the confining stress given as a function of strain [%] -> [kPa].
std::vector<double> IntegrateDuncanChang(const DuncanChangParameters& p,
                                         const std::function<double(double)>& sigma3_of_strain,
                                         const std::vector<double>& strain_percent,
                                         const OdeOptions& options = {});

}  // namespace demcal
