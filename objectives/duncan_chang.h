// Duncan-Chang hyperbolic model of triaxial curves, as the seed study uses it
// (its Eqs. 4-6). Strain in percent inside this model, as in the study's
// Table 4; stresses in kPa.
#pragma once
#include <string>
#include <vector>

#include "objectives/lab_data.h"

namespace demcal {

struct LinearFit {
  double intercept = 0, slope = 0, r2 = 0;
};
LinearFit FitLine(const std::vector<double>& x, const std::vector<double>& y);

struct DuncanChangTest {  // one test: e/q = a + b e
  double sigma3_kpa = 0;
  double a = 0, b = 0;  // [%/kPa], [1/kPa]
  double ei = 0;        // 1/a [kPa per %]
  double qf = 0;        // measured peak [kPa]
  double rf = 0;        // b q_f
  double r2 = 0;
};

struct DuncanChangFit {  // one layer count
  int layers = 0;
  std::vector<DuncanChangTest> tests;  // by sigma3
  double a = 0, b = 0;                 // at the sigma3 nearest 100 kPa (the study's Figure 7)
  double rf = 0;                       // mean over sigma3
  double k = 0, n = 0;                 // lg(E_i/P_a) = lg K + n lg(sigma3/P_a)
  double r2 = 0;                       // of that regression
};

// One fit per layer count present in `lab`, ascending. Points with q <= 0 are
// left out of the e/q regression (e/q is undefined at the origin). K and n
// need two or more tests of a layer count (NaN with one). A test the model
// cannot fit (fewer than two points with q > 0; E_i <= 0, left out of K and
// n) throws std::invalid_argument, or, when `skipped` is given, is noted
// there and left out.
std::vector<DuncanChangFit> FitDuncanChang(const LabData& lab, double pa_kpa = 101.4,
                                           std::vector<std::string>* skipped = nullptr);

// Eq. 6: q(e) for given parameters; q_f is the failure deviator.
double DuncanChangDeviator(double strain_percent, double sigma3_kpa, double k, double n, double rf,
                           double qf, double pa_kpa = 101.4);

}  // namespace demcal
