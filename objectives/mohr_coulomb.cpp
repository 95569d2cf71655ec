#include "mohr_coulomb.h"

#include <algorithm>
#include <cmath>
#include <set>
#include <stdexcept>

#include "objectives/duncan_chang.h"

namespace demcal {

namespace {
double Peak(const TriaxialRecord& t) {
  return *std::max_element(t.deviator_stress_kpa.begin(), t.deviator_stress_kpa.end());
}
}  // namespace

std::vector<MohrCoulombFit> FitMohrCoulomb(const LabData& lab, std::vector<std::string>* skipped) {
  std::set<int> layer_set;
  for (const auto& t : lab.tests) layer_set.insert(t.layers);
  std::vector<MohrCoulombFit> out;
  for (int layers : layer_set) {
    MohrCoulombFit f;
    f.layers = layers;
    std::vector<double> s, t;
    for (const auto& rec : lab.tests) {
      if (rec.layers != layers) continue;
      MohrCircle c{rec.sigma3_kpa, rec.sigma3_kpa + Peak(rec)};
      f.circles.push_back(c);
      s.push_back(c.Center());
      t.push_back(c.Radius());
    }
    std::sort(f.circles.begin(), f.circles.end(),
              [](const MohrCircle& a, const MohrCircle& b) { return a.sigma3_kpa < b.sigma3_kpa; });
    if (s.size() >= 2) {
      const LinearFit lf = FitLine(s, t);
      if (!(lf.slope > 0 && lf.slope < 1)) {
        const std::string why = "the peak circles of " + std::to_string(layers) +
                                "-layer tests give sin(phi) = " + std::to_string(lf.slope) +
                                ", outside (0, 1); check the recorded peaks";
        if (!skipped) throw std::invalid_argument(why);
        skipped->push_back("Mohr-Coulomb: " + why);
        f.phi_deg = NAN;
        f.c_kpa = NAN;
      } else {
        const double phi = std::asin(lf.slope);
        f.phi_deg = phi * 180.0 / M_PI;
        f.c_kpa = lf.intercept / std::cos(phi);
      }
    } else {
      if (skipped)
        skipped->push_back("Mohr-Coulomb envelope of the " + std::to_string(layers) +
                           "-layer tests: needs two or more confining pressures, the data have 1");
      f.phi_deg = NAN;
      f.c_kpa = NAN;
    }
    out.push_back(f);
  }
  return out;
}

std::vector<ReinforcementRow> ReinforcementEffect(const LabData& lab,
                                                  const std::vector<MohrCoulombFit>& mc,
                                                  double height,
                                                  std::vector<std::string>* skipped) {
  auto note = [&](const std::string& why) {
    if (!skipped) throw std::invalid_argument(lab.source + ": " + why);
    skipped->push_back(why);
  };
  const MohrCoulombFit* plain = nullptr;
  for (const auto& f : mc)
    if (f.layers == 0) plain = &f;
  const bool envelope = plain && std::isfinite(plain->phi_deg);
  if (!envelope)
    note(
        "equivalent confinement (delta sigma3, T_s): needs the plain-soil envelope, from "
        "plain tests (layers = 0) at two or more confining pressures");
  const double kp =
      envelope ? std::pow(std::tan(M_PI / 4 + 0.5 * plain->phi_deg * M_PI / 180.0), 2) : NAN;
  std::vector<ReinforcementRow> out;
  for (const auto& rec : lab.tests) {
    const TriaxialRecord* base = lab.Find(rec.sigma3_kpa, 0);
    if (!base) {
      note("reinforcement R of the " + std::to_string(rec.layers) +
           "-layer test at sigma3 = " + std::to_string(rec.sigma3_kpa) +
           " kPa: no plain-soil test at that sigma3 to compare it with");
      continue;
    }
    ReinforcementRow row;
    row.layers = rec.layers;
    row.sigma3_kpa = rec.sigma3_kpa;
    row.r = Peak(rec) / Peak(*base);
    row.delta_sigma3_kpa = (Peak(rec) - Peak(*base)) / kp;
    row.spacing_m = height / (rec.layers + 1);
    row.tension_kn_per_m = row.delta_sigma3_kpa * row.spacing_m;  // kPa * m = kN/m
    out.push_back(row);
  }
  std::sort(out.begin(), out.end(), [](const ReinforcementRow& a, const ReinforcementRow& b) {
    return a.layers != b.layers ? a.layers < b.layers : a.sigma3_kpa < b.sigma3_kpa;
  });
  return out;
}

}  // namespace demcal
