// Lab data loader, seed data, Duncan-Chang, Mohr-Coulomb, CVODE model and
// curve objectives.
#include <catch2/catch.hpp>
#include <cmath>

#include "objectives/curve_objective.h"
#include "objectives/duncan_chang.h"
#include "objectives/duncan_chang_ode.h"
#include "objectives/lab_data.h"
#include "objectives/lab_import.h"
#include "objectives/mohr_coulomb.h"
#include "objectives/seed_study.h"

using namespace demcal;
using Catch::Matchers::Contains;

namespace {
const char* kHeader = "sigma3_kPa,layers,axial_strain,deviator_stress_kPa\n";
std::string Rows(double s3, int layers) {
  std::string r;
  for (int k = 0; k < 5; ++k)
    r += std::to_string(s3) + "," + std::to_string(layers) + "," + std::to_string(0.01 * k) + "," +
         std::to_string(0.2 * s3 * k) + "\n";
  return r;
}
}  // namespace

TEST_CASE("lab CSV: a valid file with metadata and optional columns", "[lab]") {
  const LabData d = ParseLabCsv(
      "# source: test rig\n# drainage: undrained\n"
      "sigma3_kPa,layers,axial_strain,deviator_stress_kPa,pore_pressure_kPa\n"
      "100,0,0,0,0\n100,0,0.01,20,5\n100,0,0.02,30,8\n50,1,0,0,0\n50,1,0.01,15,1\n50,1,0.02,20,2\n",
      "t.csv");
  REQUIRE(d.tests.size() == 2);
  CHECK(d.metadata.at("drainage") == "undrained");
  CHECK(d.Find(50, 1)->deviator_stress_kpa[2] == 20);
  CHECK(d.Find(100, 0)->pore_pressure_kpa[1] == 5);
  CHECK(d.Find(200, 0) == nullptr);
}

TEST_CASE("lab CSV: each kind of bad input is a clear error with file and line", "[lab][inputs]") {
  CHECK_THROWS_WITH(ParseLabCsv("sigma3_kPa,layers,axial_strain\n100,0,0\n", "a.csv"),
                    Contains("a.csv") && Contains("missing column 'deviator_stress_kPa'") &&
                        Contains("--columns"));
  CHECK_THROWS_WITH(ParseLabCsv(std::string(kHeader) + "100,0,0,abc\n", "a.csv"),
                    Contains("a.csv:2") && Contains("not a number"));
  // q never positive: a sign error, refused with the test's first line.
  CHECK_THROWS_WITH(
      ParseLabCsv(std::string(kHeader) + "100,0,0,0\n100,0,0.01,-5\n100,0,0.02,-6\n", "a.csv"),
      Contains("a.csv:2") && Contains("never positive"));
  CHECK_THROWS_WITH(ParseLabCsv(std::string(kHeader) + "-100,0,0,0\n", "a.csv"),
                    Contains("positive"));
  CHECK_THROWS_WITH(
      ParseLabCsv(std::string(kHeader) + Rows(100, 0) + Rows(50, 0) + Rows(100, 0), "a.csv"),
      Contains("appears twice"));
  CHECK_THROWS_WITH(ParseLabCsv(std::string(kHeader) + "100,0.5,0,0\n", "a.csv"),
                    Contains("whole number"));
  CHECK_THROWS_WITH(ParseLabCsv(std::string(kHeader) + "100,0,0,0\n100,0,0.01,5\n", "a.csv"),
                    Contains("fewer than 3 points"));
  CHECK_THROWS_WITH(
      ParseLabCsv(std::string(kHeader) + "100,0,0,0,7\n", "a.csv"),
      Contains("a.csv:2") && Contains("5 cells, the header has 4") && Contains("decimal commas"));
}

TEST_CASE("tensile target CSV and its errors", "[lab][inputs]") {
  const TensileTarget t = ParseTensileCsv(SeedTensileCsv(), "seed");
  CHECK(t.ultimate_tension_kn_per_m == 50);
  CHECK(t.strain_at_ultimate == Approx(0.13));
  CHECK_THROWS_WITH(ParseTensileCsv("ultimate_tension_kN_per_m,strain_at_ultimate\n50,13\n", "g"),
                    Contains("percent"));
  CHECK_THROWS_WITH(ParseTensileCsv("tension,strain\n50,0.13\n", "g"), Contains("header"));
}

TEST_CASE("the checked-in seed data is what the rule produces", "[lab][seed]") {
  CHECK(SeedLabCsv() == seed::MakeSeedLabCsv());
  CHECK(seed::PlainCohesion() == Approx(9.44).epsilon(0.002));
  // Plain peak at 100 kPa equals R_f/b of Table 4's plain row.
  CHECK(seed::PeakDeviator(0, 100) == Approx(0.942 / 0.0072).epsilon(1e-12));
  CHECK(seed::PeakDeviator(3, 50) == Approx(1.53 * seed::PeakDeviator(0, 50)));
  const LabData d = ParseLabCsv(SeedLabCsv(), "seed");
  CHECK(d.tests.size() == 12);
}

TEST_CASE("Duncan-Chang analysis of the seed data gives back Tables 3 and 4", "[lab][seed]") {
  const LabData d = ParseLabCsv(SeedLabCsv(), "seed");
  const auto dc = FitDuncanChang(d);
  REQUIRE(dc.size() == 4);
  for (int l = 0; l < 4; ++l) {
    CHECK(dc[l].layers == l);
    CHECK(dc[l].k == Approx(seed::kTable4[l].k).epsilon(0.02));
    CHECK(dc[l].n == Approx(seed::kTable4[l].n).epsilon(0.02));
    CHECK(dc[l].rf == Approx(seed::kTable4[l].rf).epsilon(0.02));
  }
  const auto mc = FitMohrCoulomb(d);
  const auto rr = ReinforcementEffect(d, mc);
  int checked = 0;
  for (const auto& r : rr) {
    if (r.layers == 0) continue;
    const int col = r.sigma3_kpa == 50 ? 0 : r.sigma3_kpa == 100 ? 1 : 2;
    CHECK(r.r == Approx(seed::kR[r.layers - 1][col]).epsilon(0.03));
    CHECK(r.delta_sigma3_kpa > 0);
    ++checked;
  }
  CHECK(checked == 9);
}

TEST_CASE("Duncan-Chang formulas against hand-computed values", "[lab]") {
  // E_i = 2 * 100 * (200/100)^0.5 = 282.84 kPa/%; q(2%) = 2 / (1/282.84 + 2*0.9/150).
  CHECK(DuncanChangDeviator(2.0, 200, 2.0, 0.5, 0.9, 150, 100) ==
        Approx(2.0 / (1.0 / 282.842712 + 0.012)).epsilon(1e-6));
  const LinearFit f = FitLine({1, 2, 3}, {3, 5, 7});
  CHECK(f.slope == Approx(2));
  CHECK(f.intercept == Approx(1));
  CHECK(f.r2 == Approx(1));
}

TEST_CASE("Mohr-Coulomb envelope recovers c and phi from exact circles", "[lab]") {
  const double c = 12.0, phi = 25.0 * M_PI / 180;
  std::string csv = kHeader;
  for (double s3 : {50.0, 100.0, 200.0}) {
    const double qf = (2 * c * std::cos(phi) + 2 * s3 * std::sin(phi)) / (1 - std::sin(phi));
    for (int k = 0; k < 4; ++k)
      csv += std::to_string(s3) + ",0," + std::to_string(0.05 * k) + "," +
             std::to_string(qf * k / 3.0) + "\n";
  }
  const auto mc = FitMohrCoulomb(ParseLabCsv(csv, "mc"));
  REQUIRE(mc.size() == 1);
  CHECK(mc[0].c_kpa == Approx(c).epsilon(1e-5));
  CHECK(mc[0].phi_deg == Approx(25.0).epsilon(1e-5));
  // Without plain tests the reinforcement coefficient cannot be formed.
  std::string reinforced = kHeader;
  reinforced += Rows(100, 2);
  reinforced += Rows(50, 2);
  const LabData only2 = ParseLabCsv(reinforced, "r.csv");
  CHECK_THROWS_WITH(ReinforcementEffect(only2, FitMohrCoulomb(only2)), Contains("plain-soil"));
}

TEST_CASE("CVODE Duncan-Chang ODE matches the closed-form hyperbola at constant sigma3",
          "[lab][cvode]") {
  DuncanChangParameters p{3.467, 0.721, 0.965, 19.81, 19.99, 101.4};
  std::vector<double> e;
  for (int k = 0; k <= 30; ++k) e.push_back(0.5 * k);
  for (double s3 : {50.0, 100.0, 200.0}) {
    const auto q = IntegrateDuncanChang(
        p, [&](double) { return s3; }, e);
    const double qf = p.FailureDeviator(s3);
    for (size_t i = 1; i < e.size(); ++i)
      CHECK(q[i] == Approx(DuncanChangDeviator(e[i], s3, p.k, p.n, p.rf, qf)).epsilon(1e-6));
  }
}

TEST_CASE("CVODE follows a varying stress path (against a fine RK4)", "[lab][cvode]") {
  DuncanChangParameters p{1.691, 0.477, 0.942, 9.44, 19.99, 101.4};
  auto s3 = [](double e) { return 100.0 - 2.0 * e; };  // confinement falls with strain
  std::vector<double> e = {0, 2, 5, 10, 15};
  const auto q = IntegrateDuncanChang(p, s3, e);
  // Reference: classical RK4 with 150,000 steps of 1e-4 %.
  double y = 0, t = 0;
  const int n = 150000;
  const double h = 15.0 / n;
  std::vector<double> ref;
  size_t next = 1;
  for (int k = 1; k <= n; ++k) {
    const double k1 = p.TangentModulus(y, s3(t));
    const double k2 = p.TangentModulus(y + 0.5 * h * k1, s3(t + 0.5 * h));
    const double k3 = p.TangentModulus(y + 0.5 * h * k2, s3(t + 0.5 * h));
    const double k4 = p.TangentModulus(y + h * k3, s3(t + h));
    y += h / 6 * (k1 + 2 * k2 + 2 * k3 + k4);
    t = k * h;
    if (next < e.size() && std::fabs(t - e[next]) < 1e-9) {
      CHECK(q[next] == Approx(y).epsilon(1e-6));
      ++next;
    }
  }
  CHECK(next == e.size());
  // And it differs from the constant-sigma3 curve, as it should.
  const auto qc = IntegrateDuncanChang(
      p, [](double) { return 100.0; }, e);
  CHECK(q.back() < qc.back());
  CHECK_THROWS_WITH(IntegrateDuncanChang(DuncanChangParameters{}, s3, e), Contains("K"));
}

TEST_CASE("curve objective: zero for identical curves, grows with a known offset", "[objective]") {
  const LabData lab = ParseLabCsv(SeedLabCsv(), "seed");
  std::vector<SimulatedCurve> same, shifted;
  const double delta = 5.0;
  for (const auto& t : lab.tests) {
    SimulatedCurve c;
    c.sigma3_kpa = t.sigma3_kpa;
    c.layers = t.layers;
    c.axial_strain = t.axial_strain;
    c.deviator_stress_kpa = t.deviator_stress_kpa;
    same.push_back(c);
    SimulatedCurve s = same.back();
    for (double& q : s.deviator_stress_kpa) q += delta;
    shifted.push_back(s);
  }
  ObjectiveOptions o;
  const ObjectiveResult r0 = CompareCurves(lab, same, o);
  CHECK(r0.value == 0.0);
  CHECK(r0.tests.size() == 12);
  const ObjectiveResult r1 = CompareCurves(lab, shifted, o);
  for (const auto& f : r1.tests) {
    CHECK(f.rmse_kpa == Approx(delta));
    CHECK(f.peak_error_kpa == Approx(delta));
    CHECK(f.rmse_relative == Approx(delta / f.peak_lab_kpa));
  }
  // With a noise scale of 5 kPa and only the curve term, each test adds
  // weight^2 * (delta/noise)^2 = 1.
  o.noise_kpa = delta;
  o.weights.peak = 0;
  o.weights.e50 = 0;
  CHECK(CompareCurves(lab, shifted, o).value == Approx(12.0));
  // Doubling the offset quadruples it.
  for (auto& s : shifted)
    for (double& q : s.deviator_stress_kpa) q += delta;
  CHECK(CompareCurves(lab, shifted, o).value == Approx(48.0));
  // A recorded test with no simulation is an error naming it.
  same.pop_back();
  CHECK_THROWS_WITH(CompareCurves(lab, same, o), Contains("no simulated counterpart"));
}

TEST_CASE("curve objective: a recorded volume change is fitted, relative to its largest value",
          "[objective]") {
  // Three plain tests, each dilating to 2% (compression positive: -0.02).
  LabData lab;
  lab.source = "made";
  std::vector<SimulatedCurve> sims;
  for (double s3 : {50.0, 100.0, 200.0}) {
    TriaxialRecord t;
    t.sigma3_kpa = s3;
    SimulatedCurve c;
    c.sigma3_kpa = s3;
    for (int i = 0; i <= 30; ++i) {
      const double e = 0.005 * i;
      t.axial_strain.push_back(e);
      t.deviator_stress_kpa.push_back(s3 * 2 * e / (0.02 + e));
      t.volumetric_strain.push_back(-0.02 * e / 0.15);
    }
    c.axial_strain = t.axial_strain;
    c.deviator_stress_kpa = t.deviator_stress_kpa;
    c.volumetric_strain = t.volumetric_strain;
    lab.tests.push_back(t);
    sims.push_back(c);
  }
  ObjectiveOptions o;
  o.grid_points = 11;
  o.weights.peak = 0;
  o.weights.e50 = 0;
  const ObjectiveResult same = CompareCurves(lab, sims, o);
  CHECK(same.value == Approx(0.0).margin(1e-24));
  // q's 11 points and the peak and E50 terms, then the volume change's 11.
  CHECK(same.residuals.size() == 3 * (11 + 2 + 11));
  for (const auto& t : lab.tests) CHECK(ResidualsPerTest(t, o) == 11 + 2 + 11);
  // An offset of 0.002 in the volume change: a tenth of the largest, each
  // test's term (its relative RMSE squared) 0.01.
  auto shifted = sims;
  for (auto& c : shifted)
    for (double& v : c.volumetric_strain) v += 0.002;
  const ObjectiveResult r = CompareCurves(lab, shifted, o);
  CHECK(r.value == Approx(3 * 0.01));
  for (const auto& f : r.tests) {
    CHECK(f.rmse_kpa == Approx(0.0).margin(1e-12));
    CHECK(f.rmse_volumetric == Approx(0.002));
    CHECK(f.rmse_volumetric_relative == Approx(0.1));
    CHECK(f.lab_volumetric.size() == 11);
  }
  // With the noise level as the scale, each test adds (0.002 / 0.001)^2.
  o.noise_volumetric = 0.001;
  CHECK(CompareCurves(lab, shifted, o).value == Approx(3 * 4.0));
  o.noise_volumetric = 0;
  // Its weight scales it; a near-zero recording is measured against the
  // floor, not against itself.
  o.weights.volumetric = 0.5;
  CHECK(CompareCurves(lab, shifted, o).value == Approx(3 * 0.0025));
  o.weights.volumetric = 1;
  LabData flat = lab;
  for (auto& t : flat.tests)
    for (double& v : t.volumetric_strain) v = 0;
  auto off = sims;
  for (auto& c : off)
    for (double& v : c.volumetric_strain) v = 0.0001;
  CHECK(CompareCurves(flat, off, o).value == Approx(3 * 0.01));
  // Recordings without it: no volume-change residuals, whatever the
  // simulation has.
  LabData q_only = lab;
  for (auto& t : q_only.tests) t.volumetric_strain.clear();
  CHECK(CompareCurves(q_only, shifted, o).residuals.size() == 3 * (11 + 2));
  CHECK(ResidualsPerTest(q_only.tests[0], o) == 11 + 2);
  // A recorded volume change without a simulated one is an error naming
  // the test and what to do.
  auto none = sims;
  none[1].volumetric_strain.clear();
  CHECK_THROWS_WITH(CompareCurves(lab, none, o),
                    Contains("sigma3 = 100") &&
                        Contains("has a volume change but its simulation") &&
                        Contains("--hold-out volumetric"));
}

TEST_CASE("geogrid tensile terms are relative errors", "[objective]") {
  ObjectiveResult r;
  AddTensileTerms({50, 0.13}, {55, 0.13}, ObjectiveWeights{}, &r);
  REQUIRE(r.residuals.size() == 2);
  CHECK(r.residuals[0] == Approx(0.1));
  CHECK(r.residuals[1] == Approx(0.0));
  CHECK(r.value == Approx(0.01));
}
