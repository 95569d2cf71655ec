#include "seed_study.h"

#include <cmath>
#include <cstdio>
#include <sstream>

namespace demcal::seed {

namespace {
double Rad(double deg) { return deg * M_PI / 180.0; }
}  // namespace

double PlainCohesion() {
  const double s = std::sin(Rad(kPhiDeg)), c = std::cos(Rad(kPhiDeg));
  const double qf100 = kTable4[0].rf / kTable4[0].b;
  // q_f = (2 c cos(phi) + 2 sigma3 sin(phi)) / (1 - sin(phi)), solved for c.
  return (qf100 * (1 - s) - 2 * 100.0 * s) / (2 * c);
}

double PeakDeviator(int layers, double sigma3_kpa) {
  const double s = std::sin(Rad(kPhiDeg)), c = std::cos(Rad(kPhiDeg));
  const double plain = (2 * PlainCohesion() * c + 2 * sigma3_kpa * s) / (1 - s);
  if (layers == 0) return plain;
  int col = -1;
  for (int k = 0; k < 3; ++k)
    if (std::fabs(kSigma3[k] - sigma3_kpa) < 1e-9) col = k;
  if (col < 0 || layers < 1 || layers > 3) return NAN;
  return kR[layers - 1][col] * plain;
}

double RuleCurve(int layers, double sigma3_kpa, double strain_percent) {
  const DuncanChangRow& t = kTable4[layers];
  const double ei = t.k * kPa * std::pow(sigma3_kpa / kPa, t.n);
  return strain_percent / (1.0 / ei + strain_percent * t.rf / PeakDeviator(layers, sigma3_kpa));
}

std::string MakeSeedLabCsv() {
  std::ostringstream s;
  char buf[160];
  std::snprintf(buf, sizeof(buf), "%.6f", PlainCohesion());
  s << "# source: rebuilt from the tables of the seed study "
       "(../shared/seed/000_56bab84948054162.txt)\n"
       "# test: consolidated-undrained triaxial compression, clay with 0-3 layers of PET50-50 "
       "geogrid\n"
       "# drainage: undrained\n"
       "# specimen: 61.8 mm diameter x 125 mm\n"
       "# loading_rate: 0.08 mm/min\n"
       "# rule: the study prints its curves only as figures, so each curve is rebuilt from its "
       "tables:\n"
       "# rule:   peak q_f(L, s3) = R(L, s3) * q_f(0, s3), R from Table 3 (R = 1 for plain soil);\n"
       "# rule:   plain peaks from Mohr-Coulomb, q_f = (2 c cos(phi) + 2 s3 sin(phi)) / (1 - "
       "sin(phi)),\n"
       "# rule:   phi = 19.99 deg, c = "
    << buf
    << " kPa chosen so that q_f(0, 100 kPa) = R_f/b of Table 4's plain row;\n"
       "# rule:   q = e / (1/E_i + e R_f / q_f), E_i = K P_a (s3/P_a)^n, K, n, R_f from Table 4,\n"
       "# rule:   P_a = 101.4 kPa, e in percent as the study uses it, sampled 0-15% every 0.25%;\n"
       "# rule:   strains stored as fractions. Table 3's header misprints 200 kPa as 2200 kPa.\n"
       "# generated_by: demcal make-seed-data\n"
       "sigma3_kPa,layers,axial_strain,deviator_stress_kPa\n";
  for (int layers = 0; layers < kLayers; ++layers)
    for (double s3 : kSigma3)
      for (int k = 0; k <= 60; ++k) {
        const double e = 0.25 * k;
        std::snprintf(buf, sizeof(buf), "%g,%d,%.6f,%.6f\n", s3, layers, e / 100.0,
                      RuleCurve(layers, s3, e));
        s << buf;
      }
  return s.str();
}

std::string MakeSeedTensileCsv() {
  return "# source: seed study Table 2, PET50-50 woven geogrid\n"
         "ultimate_tension_kN_per_m,strain_at_ultimate\n50,0.13\n";
}

}  // namespace demcal::seed
