// The seed study's published tables (../shared/seed/000_56bab84948054162.txt)
// and the rule that rebuilds its 12 triaxial curves from them, since the
// study prints the curves only as figures.
#pragma once
#include <string>

namespace demcal::seed {

constexpr double kPa = 101.4;                  // atmospheric pressure P_a [kPa]
constexpr double kPhiDeg = 19.99;              // friction angle (Section 2.3)
constexpr double kSigma3[3] = {50, 100, 200};  // [kPa]
constexpr int kLayers = 4;                     // 0..3 geogrid layers
// Table 3: strength reinforcement coefficient R (rows: layers 1..3; columns
// sigma3 = 50, 100, 200 kPa; the header misprints 200 kPa as "2200 kPa").
constexpr double kR[3][3] = {{1.13, 1.16, 1.06}, {1.29, 1.25, 1.19}, {1.53, 1.42, 1.32}};
// Table 4: Duncan-Chang parameters (rows: layers 0..3), strain in percent.
struct DuncanChangRow {
  double a, b, rf, k, n;
};
constexpr DuncanChangRow kTable4[4] = {{0.0061, 0.0072, 0.942, 1.691, 0.477},
                                       {0.0046, 0.0062, 0.954, 2.232, 0.486},
                                       {0.0037, 0.0055, 0.959, 2.748, 0.566},
                                       {0.0028, 0.0045, 0.965, 3.467, 0.721}};
// Table 2: PET50-50 geogrid.
constexpr double kGridTensionKnPerM = 50.0;
constexpr double kGridElongation = 0.13;  // fraction

// Plain-soil cohesion c [kPa] that makes the Mohr-Coulomb peak at 100 kPa
// equal R_f/b of Table 4's plain row (about 9.44 kPa).
double PlainCohesion();
// Peak q_f(L, sigma3) [kPa] by the rule: plain peaks from Mohr-Coulomb,
// reinforced = R(L, sigma3) * plain.
double PeakDeviator(int layers, double sigma3_kpa);
// Duncan-Chang hyperbola of the rule, strain in percent, q in kPa.
double RuleCurve(int layers, double sigma3_kpa, double strain_percent);

// The lab CSV the rule produces (12 curves, 0-15% strain every 0.25%), with
// the rule in its header. objectives/data/seed_lab_curves.csv is this text.
std::string MakeSeedLabCsv();
std::string MakeSeedTensileCsv();

}  // namespace demcal::seed
