#include "calibration_report.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iterator>
#include <map>
#include <nlohmann/json.hpp>
#include <set>
#include <thread>

#include "runs/files/gnuplot_figure.h"
#include "runs/files/lab_files.h"
#include "runs/files/output_file.h"
#include "runs/files/params_file.h"

namespace demcal {

namespace {
const char* kLayerColors[] = {"#444444", "#1f77b4", "#2ca02c", "#d62728", "#9467bd", "#8c564b"};
const char* kStageColors[] = {"#9467bd", "#1f77b4", "#2ca02c", "#d62728", "#8c564b"};

std::string LayerName(int layers) {
  return layers == 0 ? "plain" : fmt::format("{} layer{}", layers, layers > 1 ? "s" : "");
}

// The latest fit of every test: validation when it ran, else the stages'.
std::vector<TestFit> LatestFits(const CalibrationSummary& s) {
  if (!s.validation.empty()) return s.validation;
  std::map<std::pair<double, int>, TestFit> m;
  for (const auto& st : s.stages)
    if (st.name != "fullscale")
      for (const auto& f : st.fits) m[{f.sigma3_kpa, f.layers}] = f;
  std::vector<TestFit> out;
  for (const auto& [k, f] : m) out.push_back(f);
  return out;
}

std::string Seeds(const std::vector<uint64_t>& seeds) {
  std::string s;
  for (auto v : seeds) s += (s.empty() ? "" : ", ") + std::to_string(v);
  return s;
}

const CalibrationStageSummary* FindStage(const CalibrationSummary& s, const std::string& name) {
  for (const auto& st : s.stages)
    if (st.name == name) return &st;
  return nullptr;
}

nlohmann::json FitJson(const TestFit& f) {
  nlohmann::json j = {{"sigma3_kPa", f.sigma3_kpa},
                      {"layers", f.layers},
                      {"rmse_kPa", f.rmse_kpa},
                      {"rmse_relative", f.rmse_relative},
                      {"peak_lab_kPa", f.peak_lab_kpa},
                      {"peak_sim_kPa", f.peak_sim_kpa},
                      {"e50_lab_MPa", f.e50_lab_kpa / 1e3},
                      {"e50_sim_MPa", f.e50_sim_kpa / 1e3}};
  if (!f.lab_volumetric.empty()) {  // fitted too
    j["rmse_volumetric"] = f.rmse_volumetric;
    j["rmse_volumetric_relative"] = f.rmse_volumetric_relative;
  }
  return j;
}

bool FitsVolumetric(const std::vector<TestFit>& fits) {
  return std::any_of(fits.begin(), fits.end(),
                     [](const TestFit& t) { return !t.lab_volumetric.empty(); });
}

// Lab points against DEM lines for every test at one sigma3: q, or (with
// `volumetric`) the recorded volume change of the tests that have one.
void CurveFigure(const std::vector<TestFit>& fits, double s3, const std::string& title,
                 const std::string& dir, const std::string& name, bool volumetric = false) {
  PlotFigure fig;
  fig.title = title;
  fig.xlabel = "axial strain (%)";
  fig.ylabel = volumetric ? "volumetric strain (%, compression +)" : "deviator stress q (kPa)";
  auto pct = [](std::vector<double> v) {
    for (double& x : v) x *= 100;
    return v;
  };
  for (const auto& f : fits) {
    if (f.sigma3_kpa != s3 || (volumetric && f.lab_volumetric.empty())) continue;
    PlotSeries lab{LayerName(f.layers) + " lab",
                   {},
                   volumetric ? pct(f.lab_volumetric) : f.lab,
                   "points",
                   kLayerColors[f.layers % 6]};
    PlotSeries sim{LayerName(f.layers) + " DEM",
                   {},
                   volumetric ? pct(f.sim_volumetric) : f.sim,
                   "lines",
                   kLayerColors[f.layers % 6]};
    for (double e : f.grid) {
      lab.x.push_back(100 * e);
      sim.x.push_back(100 * e);
    }
    fig.series.push_back(lab);
    fig.series.push_back(sim);
  }
  RenderFigure(fig, dir, name);
}

void Figures(const CalibrationConfig& config, const TensileTarget& tensile,
             const CalibrationSummary& s, const std::string& dir) {
  const std::vector<TestFit> fits = LatestFits(s);
  std::set<double> sigmas;
  for (const auto& f : fits) sigmas.insert(f.sigma3_kpa);
  for (double s3 : sigmas)
    CurveFigure(fits, s3, fmt::format("Lab (points) and calibrated DEM (lines), σ3 = {:g} kPa", s3),
                dir, fmt::format("fit_sigma3_{:g}kPa", s3));
  if (FitsVolumetric(fits))
    for (double s3 : sigmas)
      CurveFigure(
          fits, s3,
          fmt::format("Volume change: lab (points) and calibrated DEM (lines), σ3 = {:g} kPa", s3),
          dir, fmt::format("fit_volumetric_sigma3_{:g}kPa", s3), true);
  std::set<double> mean_sigmas;
  for (const auto& f : s.packing_mean) mean_sigmas.insert(f.sigma3_kpa);
  for (double s3 : mean_sigmas)
    CurveFigure(s.packing_mean, s3,
                fmt::format("Lab (points) and the DEM mean of {} packings (lines), σ3 = {:g} kPa",
                            s.packing_mean_seeds, s3),
                dir, fmt::format("fit_mean_sigma3_{:g}kPa", s3));
  {
    PlotFigure fig;
    fig.title = "Convergence: best objective so far (log10)";
    fig.xlabel = "evaluation";
    fig.ylabel = "log10 objective";
    fig.key = "top right";
    std::map<std::string, PlotSeries> by;
    int k = 0;
    for (const auto& h : s.history) {
      if (!(h.best > 0)) continue;
      if (!by.count(h.stage))
        by[h.stage] = PlotSeries{h.stage, {}, {}, "linespoints", kStageColors[k++ % 5]};
      by[h.stage].x.push_back(h.evaluation);
      by[h.stage].y.push_back(std::log10(h.best));
    }
    for (auto& [n, ser] : by) fig.series.push_back(ser);
    if (!fig.series.empty()) RenderFigure(fig, dir, "convergence");
  }
  if (const CalibrationStageSummary* g = FindStage(s, "geogrid"); g && g->tensile_run.ok) {
    PlotFigure fig;
    fig.title = "Geogrid tensile test: calibrated DEM strip and the target";
    fig.xlabel = "strain (%)";
    fig.ylabel = "tension (kN/m)";
    PlotSeries c{"DEM strip", {}, g->tensile_run.value, "lines", "#1f77b4"};
    for (double e : g->tensile_run.strain) c.x.push_back(100 * e);
    fig.series.push_back(c);
    fig.series.push_back({"target (PET50-50)",
                          {100 * tensile.strain_at_ultimate},
                          {tensile.ultimate_tension_kn_per_m},
                          "points",
                          "#d62728"});
    RenderFigure(fig, dir, "tensile");
  }
  if (!s.robustness.empty()) {
    PlotFigure fig;
    fig.title = "Peaks on other packing seeds (points) and the lab peak (line)";
    fig.xlabel = "test";
    fig.ylabel = "peak deviator (kPa)";
    PlotSeries pts{"DEM, each seed", {}, {}, "points", "#1f77b4"};
    PlotSeries lab{"lab", {}, {}, "linespoints", "#444444"};
    for (size_t i = 0; i < s.robustness.size(); ++i) {
      const auto& r = s.robustness[i];
      for (double p : r.peaks_kpa) {
        pts.x.push_back(i + 1);
        pts.y.push_back(p);
      }
      for (const auto& f : s.validation)
        if (f.sigma3_kpa == r.sigma3_kpa && f.layers == r.layers) {
          lab.x.push_back(i + 1);
          lab.y.push_back(f.peak_lab_kpa);
        }
      fig.xtics.push_back({i + 1.0, fmt::format("{:g}/{}", r.sigma3_kpa, r.layers)});
    }
    fig.series = {pts, lab};
    fig.xmin = 0;
    fig.xmax = s.robustness.size() + 1;
    RenderFigure(fig, dir, "robustness");
  }
  if (!s.full_scale.empty()) {
    PlotFigure fig;
    fig.title = fmt::format("Full scale (scale {:g}) against the lab and the calibration scale",
                            config.full_scale);
    fig.xlabel = "axial strain (%)";
    fig.ylabel = "deviator stress q (kPa)";
    for (const auto& f : s.full_scale) {
      PlotSeries lab{LayerName(f.layers) + " lab", {}, f.lab, "points", kLayerColors[f.layers % 6]};
      PlotSeries full{
          LayerName(f.layers) + " full scale", {}, f.sim, "lines", kLayerColors[f.layers % 6]};
      for (double e : f.grid) {
        lab.x.push_back(100 * e);
        full.x.push_back(100 * e);
      }
      fig.series.push_back(lab);
      fig.series.push_back(full);
      for (const auto& v : fits)
        if (v.sigma3_kpa == f.sigma3_kpa && v.layers == f.layers) {
          PlotSeries red{fmt::format("{} scale {:g}", LayerName(f.layers), config.scale),
                         {},
                         v.sim,
                         "lines",
                         kLayerColors[f.layers % 6],
                         2};
          for (double e : v.grid) red.x.push_back(100 * e);
          fig.series.push_back(red);
        }
    }
    RenderFigure(fig, dir, "fullscale");
  }
  if (s.bridged) {
    const BridgeOutput& b = s.bridge;
    std::set<double> bs;
    for (const auto& t : b.target) bs.insert(t.sigma3_kpa);
    for (double s3 : bs) {
      PlotFigure fig;
      fig.title = fmt::format("σ3 = {:g} kPa: the bridge from scale {:g} to {:g}", s3,
                              b.cheap_scale, b.target_scale);
      fig.xlabel = "axial strain (%)";
      fig.ylabel = "deviator stress q (kPa)";
      auto add = [&](const std::vector<TestFit>& fits, const std::string& what, bool lab_too,
                     int dash) {
        for (const auto& t : fits) {
          if (t.sigma3_kpa != s3) continue;
          const std::string c = kLayerColors[t.layers % 6];
          PlotSeries sim{LayerName(t.layers) + " " + what, {}, t.sim, "lines", c, dash};
          for (double e : t.grid) sim.x.push_back(100 * e);
          if (lab_too) {
            PlotSeries l{LayerName(t.layers) + " lab", sim.x, t.lab, "points", c};
            fig.series.push_back(l);
          }
          fig.series.push_back(sim);
        }
      };
      add(b.target, fmt::format("scale {:g} bridged", b.target_scale), true, 1);
      add(b.cheap_start, fmt::format("scale {:g}", b.cheap_scale), false, 2);
      add(b.target_start, fmt::format("scale {:g} before the bridge", b.target_scale), false, 3);
      RenderFigure(fig, dir, fmt::format("bridge_sigma3_{:g}kPa", s3));
    }
    PlotFigure fig;
    fig.title =
        "Bridge: target-scale objective per evaluation (the second is the replicate packing)";
    fig.xlabel = "target-scale evaluation";
    fig.ylabel = "objective";
    PlotSeries all{"evaluated", {}, {}, "linespoints", "#1f77b4"};
    PlotSeries best{"best (progress beyond the noise)", {}, {}, "lines", "#d62728"};
    double cur = NAN;
    for (const auto& it : b.numerics.iterations) {
      all.x.push_back(it.target_evaluation);
      all.y.push_back(it.objective);
      if (it.accepted) cur = it.objective;
      best.x.push_back(it.target_evaluation);
      best.y.push_back(cur);
    }
    fig.series = {all, best};
    RenderFigure(fig, dir, "bridge_convergence");
  }
}

void Report(const CalibrationConfig& config, const LabData& lab, const TensileTarget& tensile,
            const CalibrationSummary& s, const std::string& dir) {
  std::FILE* f = OpenForWriting(dir + "/report.md");
  std::fprintf(f, "# Calibration report\n\n");
  std::fprintf(f,
               "Lab data: %s (%zu tests). DEM at scale %g (%s), strain to %.0f%%, inertial "
               "number %g, packing seed(s) %s for every evaluation (common random numbers).\n\n",
               lab.source.c_str(), lab.tests.size(), config.scale,
               config.scale == 3 ? "about 1,000 particles" : "reduced", 100 * config.strain,
               config.inertial_number, Seeds(config.packing_seeds).c_str());
  WriteLabImportNotes(lab, f);
  std::fprintf(f, "%d evaluations, %zu DEM runs, %.0f s wall time", s.evaluations, s.dem_runs,
               s.wall_time_s);
  if (s.resumed_dem_runs > 0)
    std::fprintf(f,
                 " in this process; resumed: %zu more DEM runs (%.0f s of run time) came from "
                 "the journal of an earlier one (the tables count them as journal hits)",
                 s.resumed_dem_runs, s.resumed_run_time_s);
  std::fprintf(f, ".\n\n");
  std::fprintf(f,
               "## Stages\n\n| stage | free | evaluations | DEM runs | journal hits | wall "
               "time (s) | objective start | objective end | objective noise (s.d.) | "
               "optimisers |\n|---|---|---|---|---|---|---|---|---|---|\n");
  for (const auto& st : s.stages) {
    std::string free;
    for (const auto& p : st.free) free += (free.empty() ? "" : ", ") + p;
    const std::string noise =
        st.noise_objectives.empty() ? "-" : fmt::format("{:.3g}", st.objective_noise_sd);
    std::fprintf(f, "| %s | %s | %d | %zu | %zu | %.0f | %.4g | %.4g | %s | %s %s |\n",
                 st.name.c_str(), free.empty() ? "-" : free.c_str(), st.evaluations, st.dem_runs,
                 st.journal_hits, st.wall_time_s, st.objective_start, st.objective, noise.c_str(),
                 st.global_message.c_str(), st.local_message.c_str());
  }
  // The cost on a cluster, from the runs' measured times (docs/calibration.md,
  // "Across MPI ranks").
  std::fprintf(f,
               "\n### Cost here and on MPI ranks\n\nEstimated from each run's measured wall "
               "time (made now or in the journal), batch by batch, longest run first to the "
               "least loaded worker; rank 0 dispatches, so N ranks are N - 1 workers. Packing "
               "generation and start-up are not in it.\n\n| stage | batches | run time (core-s) "
               "| wall time (s) | estimated here (%u cores)",
               std::max(1u, std::thread::hardware_concurrency()));
  for (int r : kRankEstimates) std::fprintf(f, " | %d ranks", r);
  std::fprintf(f, " |\n|---|---|---|---|---");
  for (size_t k = 0; k < std::size(kRankEstimates); ++k) std::fprintf(f, "|---");
  std::fprintf(f, "|\n");
  double tot[3] = {0, 0, 0}, here = 0, run = 0;
  for (const auto& st : s.stages) {
    std::fprintf(f, "| %s | %zu | %.0f | %.0f | %.0f", st.name.c_str(), st.batches, st.run_time_s,
                 st.wall_time_s, st.estimated_wall_s_here);
    run += st.run_time_s;
    here += st.estimated_wall_s_here;
    for (size_t k = 0; k < st.estimated_wall_s_on_ranks.size() && k < 3; ++k) {
      std::fprintf(f, " | %.0f", st.estimated_wall_s_on_ranks[k]);
      tot[k] += st.estimated_wall_s_on_ranks[k];
    }
    std::fprintf(f, " |\n");
  }
  std::fprintf(f, "| all | | %.0f | %.0f | %.0f | %.0f | %.0f | %.0f |\n", run, s.wall_time_s, here,
               tot[0], tot[1], tot[2]);
  std::fprintf(f,
               "\n![convergence](convergence.png)\n\n## Parameters\n\n| parameter | unit | "
               "start | calibrated | bounds |\n|---|---|---|---|---|\n");
  std::set<std::string> freed;
  for (const auto& st : s.stages)
    for (const auto& p : st.free) freed.insert(p);
  for (const auto& p : s.calibrated.parameters()) {
    if (!freed.count(p.name)) continue;
    const CalibrationParameter* p0 = s.start.Find(p.name);
    std::fprintf(f, "| %s | %s | %.4g | **%.4g** | [%g, %g] %s |\n", p.name.c_str(), p.unit.c_str(),
                 p0 ? p0->value : NAN, p.value, p.lower, p.upper, p.log_scale ? "log" : "linear");
  }
  for (const auto& st : s.stages)
    for (const auto& c : st.compensation)
      std::fprintf(f,
                   "\n**Pressed against a limit (stage %s):** %s = %.4g is %s. A free parameter "
                   "at a bound or an implausible value often stands in for physics the model "
                   "leaves out: `demcal diagnose` tests which.\n",
                   st.name.c_str(), c.parameter.c_str(), c.value, c.reason.c_str());
  std::fprintf(f,
               "\nFixed as in the study: kappa* = kappa-bar* = %g, lambda-bar = %g. The "
               "full set is calibrated.toml (use it as --params).\n",
               s.calibrated.Find("clay.stiffness_ratio")->value,
               s.calibrated.Find("clay.bond_radius_multiplier")->value);
  if (const CalibrationStageSummary* g = FindStage(s, "geogrid"); g && g->tensile_run.ok) {
    std::fprintf(f,
                 "\n## Geogrid\n\nUltimate tension %.2f kN/m at %.2f%% strain (target %.0f "
                 "kN/m at %.0f%%).\n\n![tensile](tensile.png)\n",
                 g->tensile_run.peak, 100 * g->tensile_run.strain_at_peak,
                 tensile.ultimate_tension_kn_per_m, 100 * tensile.strain_at_ultimate);
  }
  const std::vector<TestFit> fits = LatestFits(s);
  if (!fits.empty()) {
    std::fprintf(f,
                 "\n## Fit per test (%s)\n\n| sigma3 (kPa) | layers | RMSE (kPa) | RMSE / "
                 "peak | peak lab | peak DEM | E50 lab (MPa) | E50 DEM (MPa) |\n|---|---|---|"
                 "---|---|---|---|---|\n",
                 s.validation.empty() ? "from the stages" : "validation");
    for (const auto& t : fits)
      std::fprintf(f, "| %g | %d | %.1f | %.1f%% | %.1f | %.1f | %.1f | %.1f |\n", t.sigma3_kpa,
                   t.layers, t.rmse_kpa, 100 * t.rmse_relative, t.peak_lab_kpa, t.peak_sim_kpa,
                   t.e50_lab_kpa / 1e3, t.e50_sim_kpa / 1e3);
    if (FitsVolumetric(fits)) {
      std::fprintf(f,
                   "\nThe recorded volume change is fitted too (each test's RMSE over its "
                   "largest |volumetric strain|, the scale of its residuals):\n\n| sigma3 (kPa) | "
                   "layers | RMSE volumetric strain (%%) | RMSE / largest |\n|---|---|---|---|\n");
      for (const auto& t : fits)
        if (!t.lab_volumetric.empty())
          std::fprintf(f, "| %g | %d | %.3f | %.1f%% |\n", t.sigma3_kpa, t.layers,
                       100 * t.rmse_volumetric, 100 * t.rmse_volumetric_relative);
    }
    if (!s.validation.empty())
      std::fprintf(f, "\nOrdering of the peaks across layer counts %s.\n",
                   s.peak_order_kept ? "kept at every sigma3" : "**not kept**");
    std::set<double> sigmas;
    for (const auto& t : fits) sigmas.insert(t.sigma3_kpa);
    std::fprintf(f, "\n");
    for (double s3 : sigmas) std::fprintf(f, "![sigma3 = %g kPa](fit_sigma3_%gkPa.png)\n", s3, s3);
    if (FitsVolumetric(fits))
      for (double s3 : sigmas)
        std::fprintf(f, "![volume change, sigma3 = %g kPa](fit_volumetric_sigma3_%gkPa.png)\n", s3,
                     s3);
  }
  if (!s.robustness.empty()) {
    std::fprintf(f,
                 "\n## Robustness: other packing seeds\n\nPeaks of the calibrated "
                 "parameters on the calibration seed and %zu others.\n\n| sigma3 (kPa) | "
                 "layers | mean peak | s.d. | min | max | s.d. / mean |\n|---|---|---|---|---|"
                 "---|---|\n",
                 config.robustness_seeds.size());
    for (const auto& r : s.robustness)
      std::fprintf(f, "| %g | %d | %.1f | %.1f | %.1f | %.1f | %.1f%% |\n", r.sigma3_kpa, r.layers,
                   r.mean, r.sd, r.min, r.max, 100 * r.sd / r.mean);
    std::fprintf(f, "\n![robustness](robustness.png)\n");
  }
  if (!s.packing_mean.empty()) {
    int within = 0;
    for (const auto& t : s.packing_mean) within += t.rmse_relative <= 0.10;
    std::fprintf(f,
                 "\n## Fit of the packing mean\n\nThe same tests fitted by their curve averaged "
                 "over the calibration packing and the %zu robustness packings (%zu in all): the "
                 "model's prediction without one packing's luck. The optimiser tuned the "
                 "parameters to the calibration packing, so the fit above flatters the model.\n\n"
                 "| sigma3 (kPa) | layers | RMSE / peak, mean curve | calibration packing | "
                 "peak lab | peak mean DEM |\n|---|---|---|---|---|---|\n",
                 s.packing_mean_seeds - 1, s.packing_mean_seeds);
    for (const auto& t : s.packing_mean) {
      double own = NAN;
      for (const auto& v : s.validation)
        if (v.sigma3_kpa == t.sigma3_kpa && v.layers == t.layers) own = v.rmse_relative;
      std::fprintf(f, "| %g | %d | %.1f%% | %.1f%% | %.1f | %.1f |\n", t.sigma3_kpa, t.layers,
                   100 * t.rmse_relative, 100 * own, t.peak_lab_kpa, t.peak_sim_kpa);
    }
    std::fprintf(f,
                 "\n%d of %zu mean curves within 10%% of their peak; ordering of the mean peaks "
                 "across layer counts %s.\n\n",
                 within, s.packing_mean.size(),
                 s.packing_mean_order_kept ? "kept at every sigma3" : "**not kept**");
    std::set<double> sig;
    for (const auto& t : s.packing_mean) sig.insert(t.sigma3_kpa);
    for (double s3 : sig)
      std::fprintf(f, "![mean, sigma3 = %g kPa](fit_mean_sigma3_%gkPa.png)\n", s3, s3);
  }
  if (!s.full_scale.empty()) {
    std::fprintf(f,
                 "\n## Full scale\n\nThe calibrated parameters at scale %g (%zu particles) "
                 "against the lab and the calibration scale.\n\n| sigma3 | layers | RMSE / "
                 "peak | peak lab | peak DEM full scale | peak DEM scale %g |\n|---|---|---|---|"
                 "---|---|\n",
                 config.full_scale, s.full_scale_particles, config.scale);
    for (const auto& t : s.full_scale) {
      double red = NAN;
      for (const auto& v : fits)
        if (v.sigma3_kpa == t.sigma3_kpa && v.layers == t.layers) red = v.peak_sim_kpa;
      // A fullscale stage run on its own has no calibration-scale curve.
      char reduced[32] = "– (not in this run)";
      if (!std::isnan(red)) std::snprintf(reduced, sizeof reduced, "%.1f", red);
      std::fprintf(f, "| %g | %d | %.1f%% | %.1f | %.1f | %s |\n", t.sigma3_kpa, t.layers,
                   100 * t.rmse_relative, t.peak_lab_kpa, t.peak_sim_kpa, reduced);
    }
    std::fprintf(f, "\n![full scale](fullscale.png)\n");
  }
  if (s.bridged) {
    const BridgeOutput& b = s.bridge;
    const ScaleBridgeSummary& n = b.numerics;
    std::fprintf(
        f,
        "\n## Scale bridge: scale %g to %g (%zu particles)\n\nThe parameters carried "
        "from the calibration scale to the target scale by Levenberg-Marquardt on the "
        "target residuals with the cheap Jacobian (docs/calibration.md, \"The scale "
        "bridge\"). %d target evaluations (%zu runs at scale %g, %.1f h of run time in all; "
        "%zu made now, %.0f s); %d cheap evaluations (%.1f h of run time; %zu runs made "
        "now, %.0f s). Stopped: %s.\n\n",
        b.cheap_scale, b.target_scale, b.target_particles, n.target_evaluations, b.target_runs,
        b.target_scale, b.target_run_time_s / 3600, b.target_runs_made, b.target_wall_time_s,
        n.cheap_evaluations, b.cheap_run_time_s / 3600, b.cheap_runs_made, b.cheap_wall_time_s,
        n.message.c_str());
    if (n.message.rfind("target-scale budget spent", 0) == 0) {
      std::fprintf(f,
                   "To go on from here: the same command with `--resume --target-evaluations "
                   "%d` (or more); every run made so far is served from the journal.\n\n",
                   n.target_evaluations + 3);
    }
    std::fprintf(f,
                 "| parameter | unit | scale %g | scale %g (bridged) | %.0f%% interval | dof | "
                 "determined |\n|---|---|---|---|---|---|---|\n",
                 b.cheap_scale, b.target_scale, 100 * b.interval_level);
    for (const auto& p : b.parameters) {
      std::string det = p.determined ? "yes" : "**no** (the curves do not pin it)";
      if (p.determined && !p.conditional_on.empty()) {
        det = "yes, **given** ";
        for (size_t k = 0; k < p.conditional_on.size(); ++k)
          det += (k ? ", " : "") + p.conditional_on[k];
        det += " at the bridged values (not marginal over them)";
      }
      if (p.covers_other_valley)
        det += "; widened to cover another valley as good within the noise";
      std::fprintf(f, "| %s | %s | %.5g | %.5g | %.4g – %.4g | %.1f | %s |\n", p.name.c_str(),
                   p.unit.c_str(), p.cheap_value, p.value, p.low, p.high, p.dof, det.c_str());
    }
    auto seed_list = [](const std::vector<uint64_t>& v) {
      std::string out;
      for (size_t k = 0; k < v.size(); ++k) out += (k ? ", " : "") + std::to_string(v[k]);
      return out;
    };
    const std::vector<uint64_t> path = config.TargetPathSeeds();
    std::fprintf(
        f,
        "\nThe intervals are marginal over the other determined parameters (linearised), from the "
        "final Jacobian and the measured noise (the %s run on packing%s %s against packing%s "
        "%s%s): noise objective %.4g, best objective %.4g, misfit inflation %.2f. They assume the "
        "recording scatters as much as one model packing does (exact for demcal's own "
        "recordings)%s.\n\n",
        n.noise_at_best ? "best point's" : "start's", path.size() > 1 ? "s" : "",
        seed_list(config.TargetReplicateSeeds()).c_str(), path.size() > 1 ? "s" : "",
        seed_list(path).c_str(), path.size() > 1 ? ", each evaluation their mean" : "",
        n.noise_objective, n.objective_best, n.misfit_inflation,
        path.size() > 1 ? "; the difference of two means is scaled to the residual's noise, "
                          "sqrt((k + 1) / 2)"
                        : "");
    std::fprintf(f, "The bridged objective lies %.1f s.d. of its noise %s the noise floor%s.\n\n",
                 std::fabs(n.floor_excess_sd), n.floor_excess_sd < 0 ? "below" : "above",
                 n.floor_excess_sd > 2
                     ? ": worse than the packing noise explains, so the intervals are conditional "
                       "on the valley it ended in (another may fit better; more cheap valleys "
                       "or target evaluations would tell)"
                     : "");
    auto values_line = [&](const std::vector<double>& v) {
      for (size_t k = 0; k < v.size() && k < b.parameters.size(); ++k)
        std::fprintf(f, " %s %.4g%s", b.parameters[k].name.c_str(), v[k],
                     k + 1 < v.size() ? "," : "");
    };
    if (!b.cheap_valleys.empty()) {
      std::fprintf(f,
                   "Other valleys: the cheap calibration's samples gave %zu, each descended at "
                   "scale %g and evaluated once at scale %g, then ranked with the start's by what "
                   "the linear model promised there (the cheap scale may rank them wrongly). The "
                   "bridge ended in %s.",
                   b.cheap_valleys.size(), b.cheap_scale, b.target_scale,
                   b.chosen_valley < 0
                       ? "the start's valley"
                       : ("cheap valley " + std::to_string(b.chosen_valley + 1)).c_str());
      for (size_t k = 0; k < b.cheap_valleys.size(); ++k) {
        std::fprintf(f, "\n- cheap valley %zu:", k + 1);
        values_line(b.cheap_valleys[k]);
      }
      std::fprintf(f, "\n\n");
    }
    if (!b.probed.empty() || !b.alternatives.empty()) {
      std::string names;
      for (size_t k = 0; k < b.probed.size(); ++k) names += (k ? ", " : "") + b.probed[k];
      if (!b.probed.empty())
        std::fprintf(f,
                     "The valley probe ran %s across its range at scale %g (the curves did not "
                     "respond to it where the bridge stood), the others refitted. ",
                     names.c_str(), b.cheap_scale);
      std::fprintf(
          f, "Other valleys checked at scale %g (at their linear model's bottom):", b.target_scale);
      if (b.alternatives.empty()) std::fprintf(f, " none (no candidate fitted as well).");
      for (const auto& a : b.alternatives) {
        std::fprintf(f, "\n- objective %.4g (%s):", a.objective,
                     a.within_noise ? "as good within the noise: the intervals cover it"
                                    : "worse than the best beyond the noise");
        values_line(a.values);
      }
      std::fprintf(f, "\n\n");
    }
    std::fprintf(f,
                 "| sigma3 | layers | RMSE/peak scale %g | RMSE/peak scale %g before | RMSE/peak "
                 "scale %g bridged | peak lab | peak %g | peak %g before | peak %g bridged "
                 "|\n|---|---|---|---|---|---|---|---|---|\n",
                 b.cheap_scale, b.target_scale, b.target_scale, b.cheap_scale, b.target_scale,
                 b.target_scale);
    for (size_t i = 0; i < b.target.size(); ++i) {
      const TestFit& t = b.target[i];
      const TestFit* c = i < b.cheap_start.size() ? &b.cheap_start[i] : nullptr;
      const TestFit* z = i < b.target_start.size() ? &b.target_start[i] : nullptr;
      std::fprintf(f, "| %g | %d | %.1f%% | %.1f%% | %.1f%% | %.1f | %.1f | %.1f | %.1f |\n",
                   t.sigma3_kpa, t.layers, c ? 100 * c->rmse_relative : NAN,
                   z ? 100 * z->rmse_relative : NAN, 100 * t.rmse_relative, t.peak_lab_kpa,
                   c ? c->peak_sim_kpa : NAN, z ? z->peak_sim_kpa : NAN, t.peak_sim_kpa);
    }
    std::fprintf(f,
                 "\nThe discrepancy the bridge corrected: the scale-%g parameters at scale %g "
                 "(\"before\") against the same at scale %g.\n\n| target evaluation | "
                 "objective | predicted | trust radius | Broyden | note |\n|---|---|---|---|---|"
                 "---|\n",
                 b.cheap_scale, b.target_scale, b.cheap_scale);
    for (const auto& it : n.iterations)
      std::fprintf(f, "| %d | %.5g | %.5g | %.3g | %s | %s |\n", it.target_evaluation, it.objective,
                   it.predicted, it.radius, it.broyden ? "yes" : "no", it.note.c_str());
    std::fprintf(f, "\n![bridge convergence](bridge_convergence.png)\n\n");
    std::set<double> bs;
    for (const auto& t : b.target) bs.insert(t.sigma3_kpa);
    for (double s3 : bs)
      std::fprintf(f, "![bridge, sigma3 = %g kPa](bridge_sigma3_%gkPa.png)\n", s3, s3);
  }
  // What a user runs next, on the scale the parameters hold for.
  const double at = s.bridged ? s.bridge.target_scale : config.scale;
  const std::string params = dir + "/calibrated.toml";
  // Bridged: the diagnosis' fingerprints from the cheap scale's runs.
  const std::string cheap =
      s.bridged ? fmt::format(" --fingerprint-scale {:g}", s.bridge.cheap_scale) : "";
  std::fprintf(f,
               "\n## Next\n\nThese parameters hold at scale %g. The particle-scale analysis "
               "on them (measuring spheres, force chains, VTK):\n\n    demcal micro --params %s "
               "--scale %g\n\nWhat physics the curves still miss (docs/diagnosis.md):\n\n    "
               "demcal diagnose --params %s --scale %g%s\n",
               at, params.c_str(), at, params.c_str(), at, cheap.c_str());
  std::fclose(f);
}
}  // namespace

nlohmann::json CompensationJson(const std::vector<CompensationFlag>& flags) {
  nlohmann::json out = nlohmann::json::array();
  for (const auto& c : flags)
    out.push_back({{"parameter", c.parameter},
                   {"value", c.value},
                   {"lower", c.lower},
                   {"upper", c.upper},
                   {"reason", c.reason}});
  return out;
}

void WriteCalibrationOutputs(const CalibrationConfig& config, const LabData& lab,
                             const TensileTarget& tensile, const CalibrationSummary& s,
                             const std::string& dir, bool report) {
  {
    std::ofstream t(dir + "/calibrated.toml");
    ModelParameters p = ParamsFromSpace(s.calibrated);
    p.effects = EffectsFromSpace(s.calibrated);
    t << "# calibrated by demcal calibrate (" << lab.source << ")\n" << FormatParamsToml(p);
    if (!t) throw std::runtime_error("cannot write " + dir + "/calibrated.toml");
  }
  nlohmann::json j;
  nlohmann::json params = nlohmann::json::object();
  for (const auto& p : s.calibrated.parameters()) params[p.name] = p.value;
  j["parameters"] = params;
  // Effects switched on by the calibration (also in calibrated.toml's
  // [effects.NAME]), as --effect specs.
  nlohmann::json effects = nlohmann::json::array();
  for (const auto& e : EffectsFromSpace(s.calibrated)) {
    std::string spec = e.name + ":";
    bool first = true;
    for (const auto& [k, v] : e.values) {
      spec += fmt::format("{}{}={:.10g}", first ? "" : ",", k, v);
      first = false;
    }
    effects.push_back(spec);
  }
  j["effects"] = effects;
  j["evaluations"] = s.evaluations;
  j["dem_runs"] = s.dem_runs;
  j["wall_time_s"] = s.wall_time_s;
  j["resumed_dem_runs"] = s.resumed_dem_runs;
  j["resumed_run_time_s"] = s.resumed_run_time_s;
  j["scale"] = config.scale;
  nlohmann::json tests = nlohmann::json::array();
  for (const auto& f : LatestFits(s)) tests.push_back(FitJson(f));
  j["tests"] = tests;
  nlohmann::json rmse = nlohmann::json::object(), rel = nlohmann::json::object();
  for (const auto& f : LatestFits(s)) {
    const std::string k = fmt::format("{:g}kPa_{}layers", f.sigma3_kpa, f.layers);
    rmse[k] = f.rmse_kpa;
    rel[k] = f.rmse_relative;
  }
  j["rmse_kPa"] = rmse;
  j["rmse_relative"] = rel;
  if (s.bridged) {
    // The bridged parameters are for the target scale: its fits are the
    // calibration's, the cheap scale's keep their own keys.
    const BridgeOutput& b = s.bridge;
    nlohmann::json trmse = nlohmann::json::object(), trel = nlohmann::json::object();
    nlohmann::json tfits = nlohmann::json::array(), start = nlohmann::json::array(),
                   cheap = nlohmann::json::array();
    for (const auto& f : b.target) {
      const std::string k = fmt::format("{:g}kPa_{}layers", f.sigma3_kpa, f.layers);
      trmse[k] = f.rmse_kpa;
      trel[k] = f.rmse_relative;
      tfits.push_back(FitJson(f));
    }
    for (const auto& f : b.target_start) start.push_back(FitJson(f));
    for (const auto& f : b.cheap_start) cheap.push_back(FitJson(f));
    // The cheap scale's fit is the bridge's start (the stages before it).
    nlohmann::json crmse = nlohmann::json::object(), crel = nlohmann::json::object();
    for (const auto& f : b.cheap_start) {
      const std::string k = fmt::format("{:g}kPa_{}layers", f.sigma3_kpa, f.layers);
      crmse[k] = f.rmse_kpa;
      crel[k] = f.rmse_relative;
    }
    j["rmse_kPa_cheap_scale"] = crmse;
    j["rmse_relative_cheap_scale"] = crel;
    j["rmse_kPa"] = trmse;
    j["rmse_relative"] = trel;
    j["target_scale"] = b.target_scale;
    j["target_dem_runs"] = b.target_runs;
    nlohmann::json params = nlohmann::json::array();
    for (const auto& p : b.parameters)
      params.push_back({{"name", p.name},
                        {"unit", p.unit},
                        {"cheap_scale_value", p.cheap_value},
                        {"value", p.value},
                        {"interval", {p.low, p.high}},
                        {"interval_dof", p.dof},
                        {"determined", p.determined},
                        {"conditional_on", p.conditional_on},
                        {"covers_other_valley", p.covers_other_valley}});
    nlohmann::json alts = nlohmann::json::array();
    for (const auto& a : b.alternatives)
      alts.push_back(
          {{"values", a.values}, {"objective", a.objective}, {"within_noise", a.within_noise}});
    nlohmann::json iters = nlohmann::json::array();
    for (const auto& it : b.numerics.iterations)
      iters.push_back({{"target_evaluation", it.target_evaluation},
                       {"objective", it.objective},
                       {"predicted", it.predicted},
                       {"trust_radius", it.radius},
                       {"accepted", it.accepted},
                       {"broyden_update", it.broyden},
                       {"note", it.note}});
    j["bridge"] = {{"cheap_scale", b.cheap_scale},
                   {"target_scale", b.target_scale},
                   {"target_particles", b.target_particles},
                   {"parameters", params},
                   {"interval_level", b.interval_level},
                   {"objective_start", b.numerics.objective_start},
                   {"objective", b.numerics.objective_best},
                   {"cheap_objective_start", b.numerics.cheap_objective_start},
                   {"objective_noise_sd", b.numerics.objective_noise_sd},
                   {"noise_objective", b.numerics.noise_objective},
                   {"misfit_inflation", b.numerics.misfit_inflation},
                   {"iterations", iters},
                   {"probed", b.probed},
                   {"alternatives", alts},
                   {"cheap_valleys", b.cheap_valleys},
                   {"chosen_valley", b.chosen_valley},
                   {"valleys_explored", b.numerics.valleys_explored},
                   {"floor_excess_sd", b.numerics.floor_excess_sd},
                   {"target_packing_seeds", config.TargetPathSeeds()},
                   {"target_replicate_seeds", config.TargetReplicateSeeds()},
                   {"noise_at_best", b.numerics.noise_at_best},
                   {"cheap_jacobians", b.numerics.jacobians},
                   {"stop", b.numerics.message},
                   {"target_runs", b.target_runs},
                   {"target_runs_made", b.target_runs_made},
                   {"cheap_runs_made", b.cheap_runs_made},
                   {"target_wall_time_s", b.target_wall_time_s},
                   {"target_run_time_s", b.target_run_time_s},
                   {"cheap_run_time_s", b.cheap_run_time_s},
                   {"cheap_wall_time_s", b.cheap_wall_time_s},
                   {"tests", tfits},
                   {"target_start", start},
                   {"cheap_start", cheap}};
  }
  j["peak_order_kept"] = s.peak_order_kept;
  nlohmann::json stages = nlohmann::json::array();
  for (const auto& st : s.stages) {
    nlohmann::json e = {{"name", st.name},
                        {"free", st.free},
                        {"evaluations", st.evaluations},
                        {"dem_runs", st.dem_runs},
                        {"journal_hits", st.journal_hits},
                        {"wall_time_s", st.wall_time_s},
                        {"objective_start", st.objective_start},
                        {"objective", st.objective},
                        {"objective_noise_sd", st.objective_noise_sd},
                        {"noise_probe_objectives", st.noise_objectives},
                        {"global", st.global_message},
                        {"local", st.local_message},
                        {"batches", st.batches},
                        {"run_time_s", st.run_time_s},
                        {"estimated_wall_s_here", st.estimated_wall_s_here}};
    for (size_t k = 0; k < st.estimated_wall_s_on_ranks.size(); ++k)
      e["estimated_wall_s_on_ranks"][std::to_string(kRankEstimates[k])] =
          st.estimated_wall_s_on_ranks[k];
    e["compensation"] = CompensationJson(st.compensation);
    if (st.tensile && st.tensile_run.ok)
      e["tensile"] = {{"ultimate_tension_kN_per_m", st.tensile_run.peak},
                      {"strain_at_ultimate", st.tensile_run.strain_at_peak}};
    stages.push_back(e);
  }
  j["stages"] = stages;
  nlohmann::json rob = nlohmann::json::array();
  for (const auto& r : s.robustness)
    rob.push_back({{"sigma3_kPa", r.sigma3_kpa},
                   {"layers", r.layers},
                   {"peaks_kPa", r.peaks_kpa},
                   {"mean_kPa", r.mean},
                   {"sd_kPa", r.sd}});
  j["robustness"] = rob;
  if (!s.packing_mean.empty()) {
    nlohmann::json tests = nlohmann::json::array();
    for (const auto& t : s.packing_mean) tests.push_back(FitJson(t));
    j["packing_mean"] = {{"packings", s.packing_mean_seeds},
                         {"tests", tests},
                         {"peak_order_kept", s.packing_mean_order_kept}};
  }
  nlohmann::json full = nlohmann::json::array();
  for (const auto& f : s.full_scale) full.push_back(FitJson(f));
  j["full_scale"] = full;
  j["lab_warnings"] = lab.warnings;
  {
    std::FILE* f = OpenForWriting(dir + "/summary.json");
    std::fprintf(f, "%s\n", j.dump(2).c_str());
    std::fclose(f);
  }
  {
    std::FILE* f = OpenForWriting(dir + "/history.csv");
    std::fprintf(f, "evaluation,stage,phase,status,objective,best_objective");
    for (const auto& p : s.calibrated.parameters()) std::fprintf(f, ",%s", p.name.c_str());
    std::fprintf(f, "\n");
    for (const auto& h : s.history) {
      std::fprintf(f, "%d,%s,%s,%s,%.10g,%.10g", h.evaluation, h.stage.c_str(), h.phase.c_str(),
                   h.ok ? "ok" : "failed", h.objective, h.best);
      for (double v : h.values) std::fprintf(f, ",%.10g", v);
      std::fprintf(f, "\n");
    }
    std::fclose(f);
  }
  {
    std::FILE* f = OpenForWriting(dir + "/curves.csv");
    std::fprintf(f, "sigma3_kPa,layers,axial_strain,lab_deviator_kPa,dem_deviator_kPa\n");
    for (const auto& t : LatestFits(s))
      for (size_t i = 0; i < t.grid.size(); ++i)
        std::fprintf(f, "%g,%d,%.6g,%.6g,%.6g\n", t.sigma3_kpa, t.layers, t.grid[i], t.lab[i],
                     t.sim[i]);
    std::fclose(f);
  }
  if (report) {
    Figures(config, tensile, s, dir);
    Report(config, lab, tensile, s, dir);
  }
}

}  // namespace demcal
