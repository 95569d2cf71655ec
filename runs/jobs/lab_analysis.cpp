#include "lab_analysis.h"

#include <fmt/format.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <set>
#include <stdexcept>

#include "objectives/duncan_chang.h"
#include "objectives/mohr_coulomb.h"
#include "runs/files/gnuplot_figure.h"
#include "runs/files/output_file.h"

namespace demcal {

namespace {
const char* kLayerColors[] = {"#444444", "#1f77b4", "#2ca02c", "#d62728", "#9467bd", "#8c564b"};
const char* kSigmaColors[] = {"#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd"};

std::string LayerName(int layers) {
  return layers == 0 ? "plain soil" : fmt::format("{} layer{}", layers, layers > 1 ? "s" : "");
}

void CurvePlots(const LabData& lab, const std::vector<DuncanChangFit>& dc, const std::string& dir) {
  std::set<double> sigmas;
  std::set<int> layer_set;
  for (const auto& t : lab.tests) {
    sigmas.insert(t.sigma3_kpa);
    layer_set.insert(t.layers);
  }
  for (double s3 : sigmas) {  // the study's Figures 2-4
    PlotFigure f;
    f.title = fmt::format("Stress-strain curves at σ3 = {:g} kPa", s3);
    f.xlabel = "axial strain (%)";
    f.ylabel = "deviator stress q (kPa)";
    for (const auto& t : lab.tests)
      if (t.sigma3_kpa == s3) {
        PlotSeries s{
            LayerName(t.layers), {}, t.deviator_stress_kpa, "lines", kLayerColors[t.layers % 6]};
        for (double e : t.axial_strain) s.x.push_back(100 * e);
        f.series.push_back(s);
      }
    RenderFigure(f, dir, fmt::format("curves_sigma3_{:g}kPa", s3));
  }
  for (int layers : layer_set) {
    PlotFigure f;
    f.title = "Stress-strain curves, " + LayerName(layers);
    f.xlabel = "axial strain (%)";
    f.ylabel = "deviator stress q (kPa)";
    int k = 0;
    for (const auto& t : lab.tests)
      if (t.layers == layers) {
        PlotSeries s{fmt::format("σ3 = {:g} kPa", t.sigma3_kpa),
                     {},
                     t.deviator_stress_kpa,
                     "lines",
                     kSigmaColors[k++ % 5]};
        for (double e : t.axial_strain) s.x.push_back(100 * e);
        f.series.push_back(s);
      }
    RenderFigure(f, dir, fmt::format("curves_{}_layers", layers));
  }
  // Figure 7: e/q against e at the sigma3 nearest 100 kPa, with the fitted lines.
  {
    PlotFigure f;
    f.title = "Duncan-Chang linearisation e/q = a + b e (σ3 nearest 100 kPa)";
    f.xlabel = "axial strain e (%)";
    f.ylabel = "e / q (% per kPa)";
    for (const auto& fit : dc) {
      const TriaxialRecord* rec = nullptr;
      for (const auto& t : lab.tests)
        if (t.layers == fit.layers &&
            (!rec || std::fabs(t.sigma3_kpa - 100) < std::fabs(rec->sigma3_kpa - 100)))
          rec = &t;
      PlotSeries pts{
          LayerName(fit.layers) + " (lab)", {}, {}, "points", kLayerColors[fit.layers % 6]};
      for (size_t i = 0; i < rec->axial_strain.size(); ++i)
        if (rec->deviator_stress_kpa[i] > 0 && rec->axial_strain[i] > 0 && i % 4 == 0) {
          pts.x.push_back(100 * rec->axial_strain[i]);
          pts.y.push_back(100 * rec->axial_strain[i] / rec->deviator_stress_kpa[i]);
        }
      const double e1 = 100 * rec->axial_strain.back();
      PlotSeries line{fmt::format("fit a = {:.4f}, b = {:.4f}", fit.a, fit.b),
                      {0, e1},
                      {fit.a, fit.a + fit.b * e1},
                      "lines",
                      kLayerColors[fit.layers % 6]};
      f.series.push_back(pts);
      f.series.push_back(line);
    }
    RenderFigure(f, dir, "duncan_chang_linear_fit");
  }
  // Figure 8: lg(E_i/P_a) against lg(sigma3/P_a).
  {
    PlotFigure f;
    f.title = "Initial modulus: lg(E_i/P_a) = lg K + n lg(σ3/P_a)";
    f.xlabel = "lg(σ3 / P_a)";
    f.ylabel = "lg(E_i / P_a)";
    for (const auto& fit : dc) {
      if (!std::isfinite(fit.k)) continue;
      PlotSeries pts{LayerName(fit.layers), {}, {}, "points", kLayerColors[fit.layers % 6]};
      for (const auto& t : fit.tests) {
        pts.x.push_back(std::log10(t.sigma3_kpa / 101.4));
        pts.y.push_back(std::log10(t.ei / 101.4));
      }
      const double x0 = pts.x.front(), x1 = pts.x.back();
      PlotSeries line{fmt::format("K = {:.3f}, n = {:.3f}", fit.k, fit.n),
                      {x0, x1},
                      {std::log10(fit.k) + fit.n * x0, std::log10(fit.k) + fit.n * x1},
                      "lines",
                      kLayerColors[fit.layers % 6]};
      f.series.push_back(pts);
      f.series.push_back(line);
    }
    RenderFigure(f, dir, "duncan_chang_modulus_fit");
  }
  // Figure 9: model (Eq. 6 with the fitted parameters) against the tests.
  {
    PlotFigure f;
    f.title = "Duncan-Chang model against the tests (σ3 nearest 100 kPa)";
    f.xlabel = "axial strain (%)";
    f.ylabel = "deviator stress q (kPa)";
    for (const auto& fit : dc) {
      const DuncanChangTest* t = &fit.tests[0];
      for (const auto& u : fit.tests)
        if (std::fabs(u.sigma3_kpa - 100) < std::fabs(t->sigma3_kpa - 100)) t = &u;
      const TriaxialRecord* rec = lab.Find(t->sigma3_kpa, fit.layers);
      PlotSeries lab_s{
          LayerName(fit.layers) + " test", {}, {}, "points", kLayerColors[fit.layers % 6]};
      PlotSeries model{
          LayerName(fit.layers) + " model", {}, {}, "lines", kLayerColors[fit.layers % 6]};
      for (size_t i = 0; i < rec->axial_strain.size(); i += 4) {
        lab_s.x.push_back(100 * rec->axial_strain[i]);
        lab_s.y.push_back(rec->deviator_stress_kpa[i]);
      }
      // One test alone has no K, n: use its own E_i.
      const double kk = std::isfinite(fit.k) ? fit.k : t->ei / 101.4;
      const double nn = std::isfinite(fit.n) ? fit.n : 0.0;
      for (int k = 0; k <= 60; ++k) {
        const double e = 100 * rec->axial_strain.back() * k / 60.0;
        model.x.push_back(e);
        model.y.push_back(DuncanChangDeviator(e, t->sigma3_kpa, kk, nn, fit.rf, t->qf));
      }
      f.series.push_back(lab_s);
      f.series.push_back(model);
    }
    RenderFigure(f, dir, "duncan_chang_model_check");
  }
}

void MohrPlots(const std::vector<MohrCoulombFit>& mc, const std::string& dir) {
  // Figure 5: peak circles and envelopes.
  PlotFigure f;
  f.title = "Mohr circles at peak and strength envelopes";
  f.key = "outside below";
  f.xlabel = "normal stress sigma (kPa)";
  f.ylabel = "shear stress tau (kPa)";
  f.equal_axes = true;
  f.ymin = 0;
  f.xmin = 0;
  double smax = 0;
  for (const auto& fit : mc) {
    bool first = true;
    for (const auto& c : fit.circles) {
      PlotSeries s{
          first ? LayerName(fit.layers) : "", {}, {}, "lines", kLayerColors[fit.layers % 6]};
      first = false;
      for (int k = 0; k <= 90; ++k) {
        const double th = M_PI * k / 90.0;
        s.x.push_back(c.Center() + c.Radius() * std::cos(th));
        s.y.push_back(c.Radius() * std::sin(th));
      }
      smax = std::max(smax, c.sigma1_kpa);
      f.series.push_back(s);
    }
  }
  for (const auto& fit : mc) {
    if (!std::isfinite(fit.phi_deg)) continue;
    const double t = std::tan(fit.phi_deg * M_PI / 180.0);
    f.series.push_back({fmt::format("{}: c = {:.2f} kPa, phi = {:.2f} deg", LayerName(fit.layers),
                                    fit.c_kpa, fit.phi_deg),
                        {0, smax},
                        {fit.c_kpa, fit.c_kpa + t * smax},
                        "lines",
                        kLayerColors[fit.layers % 6],
                        2});
  }
  RenderFigure(f, dir, "mohr_circles");
  // Figure 6: c and phi against the number of layers.
  PlotFigure g;
  g.title = "Shear strength indices against geogrid layers";
  g.xlabel = "geogrid layers";
  g.ylabel = "c (kPa), phi (deg)";
  PlotSeries c{"cohesion c (kPa)", {}, {}, "linespoints", "#1f77b4"};
  PlotSeries p{"friction angle phi (deg)", {}, {}, "linespoints", "#d62728"};
  for (const auto& fit : mc) {
    c.x.push_back(fit.layers);
    c.y.push_back(fit.c_kpa);
    p.x.push_back(fit.layers);
    p.y.push_back(fit.phi_deg);
  }
  g.series = {c, p};
  g.ymin = 0;
  RenderFigure(g, dir, "strength_vs_layers");
}
}  // namespace

nlohmann::json AnalyzeLab(const LabData& lab, const std::string& dir, bool plots) {
  std::filesystem::create_directories(dir);
  // What the data allow: every analysis that has its tests, and a note for
  // each that has not.
  std::vector<std::string> skipped;
  const std::vector<DuncanChangFit> dc = FitDuncanChang(lab, 101.4, &skipped);
  const std::vector<MohrCoulombFit> mc = FitMohrCoulomb(lab, &skipped);
  bool have_plain = false, have_reinforced = false;
  for (const auto& t : lab.tests) (t.layers == 0 ? have_plain : have_reinforced) = true;
  std::vector<ReinforcementRow> rr;
  if (have_plain && have_reinforced)
    rr = ReinforcementEffect(lab, mc, 0.125, &skipped);
  else
    skipped.push_back(std::string("reinforcement R and equivalent confinement: need plain (layers "
                                  "= 0) and reinforced tests at a common sigma3; the data have ") +
                      (have_plain ? "plain tests only" : "reinforced tests only"));

  std::FILE* f = OpenForWriting(dir + "/duncan_chang.csv");
  fmt::print(f, "layers,a,b,R_f,K,n\n");
  for (const auto& d : dc)
    fmt::print(f, "{},{:.6g},{:.6g},{:.6g},{:.6g},{:.6g}\n", d.layers, d.a, d.b, d.rf, d.k, d.n);
  std::fclose(f);
  f = OpenForWriting(dir + "/duncan_chang_tests.csv");
  fmt::print(f, "layers,sigma3_kPa,a,b,E_i_kPa_per_percent,q_f_kPa,R_f,r2\n");
  for (const auto& d : dc)
    for (const auto& t : d.tests)
      fmt::print(f, "{},{:g},{:.6g},{:.6g},{:.6g},{:.6g},{:.6g},{:.6g}\n", d.layers, t.sigma3_kpa,
                 t.a, t.b, t.ei, t.qf, t.rf, t.r2);
  std::fclose(f);
  f = OpenForWriting(dir + "/mohr_coulomb.csv");
  fmt::print(f, "layers,c_kPa,phi_deg\n");
  for (const auto& m : mc) fmt::print(f, "{},{:.6g},{:.6g}\n", m.layers, m.c_kpa, m.phi_deg);
  std::fclose(f);
  f = OpenForWriting(dir + "/reinforcement_R.csv");
  fmt::print(f, "layers,sigma3_kPa,R\n");
  for (const auto& r : rr) fmt::print(f, "{},{:g},{:.6g}\n", r.layers, r.sigma3_kpa, r.r);
  std::fclose(f);
  f = OpenForWriting(dir + "/equivalent_confinement.csv");
  fmt::print(f, "layers,sigma3_kPa,delta_sigma3_kPa,spacing_m,T_s_kN_per_m\n");
  for (const auto& r : rr)
    fmt::print(f, "{},{:g},{:.6g},{:.6g},{:.6g}\n", r.layers, r.sigma3_kpa, r.delta_sigma3_kpa,
               r.spacing_m, r.tension_kn_per_m);
  std::fclose(f);

  nlohmann::json j;
  j["source"] = lab.source;
  j["tests"] = lab.tests.size();
  for (const auto& d : dc)
    j["duncan_chang"].push_back(
        {{"layers", d.layers}, {"a", d.a}, {"b", d.b}, {"R_f", d.rf}, {"K", d.k}, {"n", d.n}});
  for (const auto& m : mc)
    j["mohr_coulomb"].push_back({{"layers", m.layers}, {"c_kPa", m.c_kpa}, {"phi_deg", m.phi_deg}});
  for (const auto& r : rr)
    j["reinforcement"].push_back({{"layers", r.layers},
                                  {"sigma3_kPa", r.sigma3_kpa},
                                  {"R", r.r},
                                  {"delta_sigma3_kPa", r.delta_sigma3_kpa},
                                  {"T_s_kN_per_m", r.tension_kn_per_m}});
  j["skipped"] = skipped;
  j["import_warnings"] = lab.warnings;
  std::ofstream(dir + "/summary.json") << j.dump(2) << "\n";
  if (plots) {
    CurvePlots(lab, dc, dir);
    MohrPlots(mc, dir);
  }
  return j;
}

}  // namespace demcal
