// A closed-form stand-in for the DEM behind calibrate/'s ModelEvaluator:
// q is explicit in the clay friction and modulus and in two effects of
// distinct shapes (rolling resistance: a hump at 5% strain; platen
// friction: a late upturn), with a seed-dependent "packing" perturbation. Tests of the
// calibration stages and the diagnosis steps run on it in milliseconds,
// with answers known exactly.
#pragma once
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <random>
#include <string>
#include <vector>

#include "calibrate/model_evaluator.h"

namespace demcal::fake {

inline constexpr double kTrueFriction = 0.35, kTrueModulus = 1.2e8;

inline double EffectValue(const std::vector<EffectRequest>& effects, const std::string& name) {
  for (const auto& e : effects)
    if (e.name == name) return e.values.at("friction");
  return 0;
}

// The calibrated point at the truth (the effects off).
inline ModelParameters AtTruth() {
  ModelParameters p;
  p.clay.friction = kTrueFriction;
  p.clay.effective_modulus = kTrueModulus;
  return p;
}

// The packing's share of q [kPa]: a sum of strain harmonics with phases
// from the seed, rough on the scale of the effects' shapes (as DEM packing
// noise is), so that no seed's realisation looks like an effect.
inline double PackingNoise(double sigma3, uint64_t seed, double e) {
  uint64_t z = seed * 0x9e3779b97f4a7c15ull + 12345;
  double q = 0;
  for (int m = 3; m <= 9; ++m) {
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
    const double phase = 6.283185307179586 * static_cast<double>(z >> 11) / 9007199254740992.0;
    q += std::sin(6.283185307179586 * m * e / 0.15 + phase);
  }
  return sigma3 * 0.002 * q;
}

// q [kPa] of the closed-form model at axial strain e.
inline double FakeQ(double sigma3, double mu, double modulus, double mu_r, double mu_p,
                    uint64_t seed, double e) {
  const double peak = sigma3 * (1 + 4 * mu);
  const double e0 = 0.008 * (1e8 / modulus);
  double q = peak * (1 - std::exp(-e / e0));
  q += sigma3 * 2.5 * mu_r * (e / 0.05) * std::exp(1 - e / 0.05);  // rolling: a hump at 5%
  q += sigma3 * 3.0 * mu_p * (e / 0.15) * (e / 0.15);              // platen friction: a late upturn
  return q + PackingNoise(sigma3, seed, e);
}

class FakeModel : public ModelEvaluator {
 public:
  // q [kPa] of request rq at axial strain e (a test's own model overrides it).
  virtual double Q(const DemRequest& rq, double e) const {
    return FakeQ(rq.sigma3_kpa, rq.params.clay.friction, rq.params.clay.effective_modulus,
                 EffectValue(rq.effects, "rolling_resistance"),
                 EffectValue(rq.effects, "platen_friction"), rq.seed, e);
  }
  // Volumetric strain of request rq at e; NaN = not simulated (the default).
  virtual double V(const DemRequest& /*rq*/, double /*e*/) const { return NAN; }
  std::vector<DemResult> Run(const std::vector<DemRequest>& requests) override {
    std::vector<DemResult> out;
    for (const DemRequest& rq : requests) {
      DemResult r;
      r.ok = true;
      r.particles = 1000;
      for (int k = 0; k < 76; ++k) {
        const double e = rq.strain * k / 75.0;
        r.strain.push_back(e);
        r.value.push_back(Q(rq, e));
        const double v = V(rq, e);
        if (!std::isnan(v)) r.volumetric.push_back(v);
      }
      r.peak = *std::max_element(r.value.begin(), r.value.end());
      out.push_back(r);
      ++stats_.dem_runs;
    }
    return out;
  }
  RunnerStats stats() const override { return stats_; }

 private:
  RunnerStats stats_;
};

// Recordings of the closed-form model on packing seed 101 with 0.3 kPa of
// white noise; `dip_kpa` is taken off the 100 kPa test's first 2% of strain
// (inside its initial window: the recorded peak is late on these curves).
inline LabData FakeRecordings(double mu_r, double mu_p, double dip_kpa = 0) {
  LabData lab;
  lab.source = "fake.csv";
  std::mt19937 rng(7);
  std::normal_distribution<double> noise(0, 0.3);
  for (double s3 : {50.0, 100.0, 200.0}) {
    TriaxialRecord t;
    t.sigma3_kpa = s3;
    t.first_line = 2;
    t.source = lab.source;
    for (int k = 0; k <= 60; ++k) {
      const double e = 0.15 * k / 60.0;
      t.axial_strain.push_back(e);
      double q = FakeQ(s3, kTrueFriction, kTrueModulus, mu_r, mu_p, 101, e) + noise(rng);
      if (s3 == 100 && e <= 0.02 && k > 0) q -= dip_kpa;
      t.deviator_stress_kpa.push_back(q);
    }
    lab.tests.push_back(t);
  }
  return lab;
}

// Recordings of another closed form, `curve(sigma3, e)` in kPa, on the
// same tests and strains as FakeRecordings, with 0.3 kPa of white noise
// drawn from `noise_seed`.
template <class Curve>
LabData RecordingsOf(const Curve& curve, unsigned noise_seed) {
  LabData lab = FakeRecordings(0, 0);
  std::mt19937 rng(noise_seed);
  std::normal_distribution<double> noise(0, 0.3);
  for (auto& t : lab.tests)
    for (size_t k = 0; k < t.axial_strain.size(); ++k)
      t.deviator_stress_kpa[k] = curve(t.sigma3_kpa, t.axial_strain[k]) + noise(rng);
  return lab;
}

}  // namespace demcal::fake
