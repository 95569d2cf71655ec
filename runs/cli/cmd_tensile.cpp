// `demcal tensile`: the wide-width tensile test of a geogrid strip.
#include <fmt/format.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <filesystem>
#include <fstream>
#include <memory>
#include <nlohmann/json.hpp>
#include <thread>

#include "kernel/tensile_protocol.h"
#include "runs/cli/progress.h"
#include "runs/cli/subcommand.h"
#include "runs/executor/triaxial_setup.h"
#include "runs/files/gnuplot_figure.h"
#include "runs/files/lab_files.h"
#include "runs/files/params_file.h"

namespace demcal {

namespace {

struct TensileArgs {
  std::string params, out = "results/tensile";
  int ribs = 5, apertures = 10, threads = 0;
  double rate = 5.0, max_strain = 0.3;
  bool quiet = false, no_plots = false;
};

int CmdTensile(const TensileArgs& a) {
  const ModelParameters params = a.params.empty() ? ModelParameters{} : ReadParamsFile(a.params);
  TensileOptions o;
  o.grid = GridFor(params);
  o.ribs = a.ribs;
  o.apertures = a.apertures;
  o.strain_rate = a.rate;
  o.max_strain = a.max_strain;
  o.system.threads = a.threads > 0 ? a.threads : std::max(1u, std::thread::hardware_concurrency());
  const TensileResult r = RunTensileTest(params.geogrid, o, StderrProgress(a.quiet));
  std::filesystem::create_directories(a.out);
  {
    std::FILE* f = std::fopen((a.out + "/tensile.csv").c_str(), "w");
    if (!f) throw std::runtime_error("cannot write " + a.out + "/tensile.csv");
    std::fprintf(f, "strain,tension_kN_per_m,intact_bonds,broken_bonds\n");
    for (const auto& p : r.curve)
      std::fprintf(f, "%.8g,%.8g,%zu,%zu\n", p.strain, p.tension_kn_per_m, p.intact_bonds,
                   p.broken_bonds);
    std::fclose(f);
  }
  nlohmann::json j = {{"ultimate_tension_kN_per_m", r.ultimate_tension_kn_per_m},
                      {"strain_at_ultimate", r.strain_at_ultimate},
                      {"ribs", r.ribs},
                      {"particles", r.particles},
                      {"bonds", r.bonds},
                      {"bonds_broken", r.breaks.size()},
                      {"length_m", r.length_m},
                      {"width_m", r.width_m},
                      {"steps", r.steps},
                      {"timestep_s", r.timestep},
                      {"wall_time_s", r.wall_time_s},
                      {"strain_rate_per_s", a.rate}};
  std::ofstream(a.out + "/summary.json") << j.dump(2) << "\n";
  if (!a.no_plots) {
    PlotSeries s{"demcal strip", {}, {}, "lines", "#1f77b4"};
    for (const auto& p : r.curve) {
      s.x.push_back(100 * p.strain);
      s.y.push_back(p.tension_kn_per_m);
    }
    const TensileTarget target = LoadTensileTarget("");
    PlotSeries t{"PET50-50 target",
                 {100 * target.strain_at_ultimate},
                 {target.ultimate_tension_kn_per_m},
                 "points",
                 "#d62728"};
    PlotFigure fig{fmt::format("Wide-width tensile test, {} ribs", r.ribs),
                   "strain (%)",
                   "tension (kN/m)",
                   {s, t}};
    fig.ymin = 0;
    fig.ymax = 1.15 * std::max(r.ultimate_tension_kn_per_m, target.ultimate_tension_kn_per_m);
    RenderFigure(fig, a.out, "tensile");
  }
  std::printf("tensile: %d ribs, %zu particles: ultimate %.2f kN/m at %.2f%% strain (%.1f s)\n",
              r.ribs, r.particles, r.ultimate_tension_kn_per_m, 100 * r.strain_at_ultimate,
              r.wall_time_s);
  std::printf("results: %s/tensile.csv, %s/summary.json%s\n", a.out.c_str(), a.out.c_str(),
              a.no_plots ? "" : ", tensile.png/svg");
  return 0;
}

}  // namespace

namespace {
struct TensileCommand {
  TensileArgs ten;
};
}  // namespace

Subcommand AddTensileCommand(CLI::App& app) {
  auto s = std::make_shared<TensileCommand>();
  CLI::App* tn = app.add_subcommand(
      "tensile", "wide-width tensile test of a geogrid strip (ribs clamped at both ends)");
  tn->add_option("--params", s->ten.params, "TOML micro-parameters ([geogrid] section)");
  tn->add_option("--ribs", s->ten.ribs, "longitudinal ribs (width = ribs x 20 mm)")
      ->capture_default_str();
  tn->add_option("--apertures", s->ten.apertures, "strip length in 20 mm apertures")
      ->capture_default_str();
  tn->add_option("--rate", s->ten.rate, "strain rate of the clamps [1/s]")->capture_default_str();
  tn->add_option("--max-strain", s->ten.max_strain, "stop here if the strip has not failed [-]")
      ->capture_default_str();
  tn->add_option("--threads", s->ten.threads, "OpenMP threads; 0 = all cores")
      ->capture_default_str();
  tn->add_option("--out", s->ten.out, "output folder")->capture_default_str();
  tn->add_flag("--quiet", s->ten.quiet, "no progress on stderr");
  tn->add_flag("--no-plots", s->ten.no_plots, "no PNG/SVG figure");

  return {tn, [s] { return CmdTensile(s->ten); }};
}

}  // namespace demcal
