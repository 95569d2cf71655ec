#include "micro_study.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <optional>
#include <stdexcept>
#include <thread>
#include <unordered_map>

#include "kernel/physics_version.h"
#include "kernel/triaxial_protocol.h"
#include "runs/cli/progress.h"
#include "runs/executor/packing_cache.h"
#include "runs/executor/triaxial_setup.h"
#include "runs/files/gnuplot_figure.h"
#include "runs/files/h5_file.h"
#include "runs/files/triaxial_output.h"
#include "runs/files/vtk_writer.h"

namespace demcal {

namespace {
namespace fs = std::filesystem;

struct Case {
  double sigma3 = 100;
  int layers = 0;
  TriaxialResult result;
  std::string name() const { return fmt::format("s{:g}_L{}", sigma3, layers); }
  std::string label() const {
    return fmt::format("{}, {:g} kPa",
                       layers == 0   ? std::string("plain")
                       : layers == 1 ? std::string("1 layer")
                                     : fmt::format("{} layers", layers),
                       sigma3);
  }
};

const ParticleSnapshot* SnapshotAt(const TriaxialResult& r, double strain) {
  const ParticleSnapshot* best = nullptr;
  for (const auto& s : r.snapshots)
    if (!best || std::fabs(s.axial_strain - strain) < std::fabs(best->axial_strain - strain))
      best = &s;
  return best;
}

double Std(const std::vector<double>& v) {
  double m = 0;
  for (double x : v) m += x / v.size();
  double s = 0;
  for (double x : v) s += (x - m) * (x - m);
  return v.size() > 1 ? std::sqrt(s / (v.size() - 1)) : 0;
}

// Contact-force chains in a slab |y| < half around the x-z plane through the
// axis: each contact a line whose width and colour grow with its normal force
// (one colour scale, fmax, for all the cases of a figure); grid particles as
// black dots.
void ForceChainFigure(const Case& c, const std::string& dir, const std::string& name, double fmax,
                      double half) {
  const ParticleSnapshot* s = SnapshotAt(c.result, 1.0);
  std::unordered_map<uint32_t, size_t> at;
  for (size_t i = 0; i < s->tag.size(); ++i) at[s->tag[i]] = i;
  const std::string data = (fs::path(dir) / (name + ".chains")).string();
  const std::string grid = (fs::path(dir) / (name + ".grid")).string();
  // Four force classes drawn with growing line widths (gnuplot has no
  // variable width for vectors), each coloured on the common scale.
  constexpr int kClasses = 4;
  {
    std::vector<std::string> blocks(kClasses);
    for (size_t k = 0; k < s->tag_i.size(); ++k) {
      const size_t i = at.at(s->tag_i[k]), j = at.at(s->tag_j[k]);
      if (std::fabs(s->y[i]) > half || std::fabs(s->y[j]) > half || s->fn[k] <= 0) continue;
      const int cls = std::min(kClasses - 1, static_cast<int>(kClasses * s->fn[k] / fmax));
      blocks[cls] +=
          fmt::format("{:.5g} {:.5g} {:.5g} {:.5g} {:.5g}\n", 1e3 * s->x[i], 1e3 * s->z[i],
                      1e3 * (s->x[j] - s->x[i]), 1e3 * (s->z[j] - s->z[i]), s->fn[k]);
    }
    std::ofstream d(data), g(grid);
    for (const auto& b : blocks) d << (b.empty() ? std::string("nan nan 0 0 0\n") : b) << "\n\n";
    for (size_t i = 0; i < s->x.size(); ++i)
      if (s->group[i] == static_cast<uint8_t>(Group::kGrid) && std::fabs(s->y[i]) < half)
        g << 1e3 * s->x[i] << " " << 1e3 * s->z[i] << "\n";
    g << "nan nan\n";
  }
  const std::string script = (fs::path(dir) / (name + ".gp")).string();
  std::ofstream gp(script);
  gp << "set terminal pngcairo size 700,1000 noenhanced font 'Sans,11'\n"
     << "set output '" << (fs::path(dir) / (name + ".png")).string() << "'\n"
     << "set title 'Contact forces, " << c.label() << ", axial strain "
     << fmt::format("{:.1f}%", 100 * s->axial_strain) << "'\n"
     << "set xlabel 'x (mm)'\nset ylabel 'z (mm)'\nset size ratio -1\n"
     << "set palette defined (0 '#dddddd', 0.3 '#f2c14e', 0.7 '#e4572e', 1 '#8b0000')\n"
     << "set cbrange [0:" << fmax << "]\nset cblabel 'normal force (N)'\nunset key\n"
     << "plot ";
  for (int k = 0; k < kClasses; ++k)
    gp << "'" << data << "' index " << k << " using 1:2:3:4:5 with vectors nohead lw "
       << 0.4 + 1.0 * k << " lc palette, \\\n     ";
  gp << "'" << grid << "' using 1:2 with points pt 7 ps 0.5 lc rgb 'black'\n";
  gp.close();
  if (std::system(("gnuplot '" + script + "' 2>/dev/null").c_str()) != 0)
    throw std::runtime_error("gnuplot failed drawing " + name);
  fs::remove(script);
  fs::remove(data);
  fs::remove(grid);
}

// Displacement vectors (0 -> snapshot strain) of the particles in the slab.
void DisplacementFigure(const Case& c, const std::string& dir, const std::string& name,
                        double half) {
  const ParticleSnapshot* s0 = SnapshotAt(c.result, 0.0);
  const ParticleSnapshot* s1 = SnapshotAt(c.result, 1.0);
  std::unordered_map<uint32_t, size_t> at;
  for (size_t i = 0; i < s1->tag.size(); ++i) at[s1->tag[i]] = i;
  PlotSeries soil{"soil", {}, {}, "vectors", "#1f77b4"};
  const std::string data = (fs::path(dir) / (name + ".disp")).string();
  {
    std::ofstream d(data);
    for (size_t i = 0; i < s0->tag.size(); ++i) {
      if (std::fabs(s0->y[i]) > half) continue;
      const size_t j = at.at(s0->tag[i]);
      d << 1e3 * s0->x[i] << " " << 1e3 * s0->z[i] << " " << 1e3 * (s1->x[j] - s0->x[i]) << " "
        << 1e3 * (s1->z[j] - s0->z[i]) << " " << int(s0->group[i]) << "\n";
    }
  }
  const std::string script = (fs::path(dir) / (name + ".gp")).string();
  std::ofstream gp(script);
  gp << "set terminal pngcairo size 700,1000 noenhanced font 'Sans,11'\n"
     << "set output '" << (fs::path(dir) / (name + ".png")).string() << "'\n"
     << "set title 'Displacements 0 to " << fmt::format("{:.1f}%", 100 * s1->axial_strain) << ", "
     << c.label() << " (true scale)'\n"
     << "set xlabel 'x (mm)'\nset ylabel 'z (mm)'\nset size ratio -1\nunset key\n"
     << "plot '" << data
     << "' using 1:2:3:4:($5 > 0 ? 0xd62728 : 0x1f77b4) with vectors "
        "head size 0.6,20 filled lc rgb variable\n";
  gp.close();
  if (std::system(("gnuplot '" + script + "' 2>/dev/null").c_str()) != 0)
    throw std::runtime_error("gnuplot failed drawing " + name);
  fs::remove(script);
  fs::remove(data);
}

// What a case's result depends on besides the parameters (not the thread
// count: results are the same bits on any). Stored in its run.h5.
std::string CaseSettings(const MicroOptions& o, double sigma3, int layers) {
  std::string s = fmt::format("sigma3_kPa={:.17g} layers={} scale={:.17g} seed={} strain={:.17g}",
                              sigma3, layers, o.scale, o.seed, o.snapshot_strain);
  s += " spheres=";
  for (double h : o.sphere_heights) s += fmt::format("{:.17g},", h);
  s +=
      fmt::format(" sphere_diameter_m={:.17g} loading_ramp={:.17g} inertial_number={:.17g}{}",
                  o.sphere_diameter, o.loading_ramp_strain, o.inertial_number, PhysicsVersionTag());
  return s;
}

// The case's result from DIR/CASE/run.h5 if --resume and it is there;
// an error if it was run with other settings.
std::optional<TriaxialResult> ResumedCase(const std::string& h5, const std::string& settings,
                                          const std::string& params_toml) {
  if (!fs::exists(h5)) return std::nullopt;
  {
    const H5File f(h5, H5File::kRead);
    std::string was;
    try {
      was = f.ReadStringAttribute("/", "micro_settings");
    } catch (const std::runtime_error&) {
      throw std::runtime_error("micro --resume: " + h5 +
                               " holds no micro settings (not written by demcal micro, or "
                               "before it could resume); remove its folder, or use another --out");
    }
    const std::string why = was != settings ? "settings " + was + " (now " + settings + ")"
                            : f.ReadStringAttribute("/", "params_toml") != params_toml
                                ? std::string("other --params")
                                : std::string();
    if (!why.empty())
      throw std::runtime_error("micro --resume: " + h5 + " was run with " + why +
                               "; remove its folder, or use another --out");
  }
  return ReadRunH5(h5);
}
}  // namespace

MicroSummary RunMicroStudy(const ModelParameters& params, MicroOptions o) {
  MicroSummary summary;
  // Checked before the packing (minutes at scale 1) is built.
  if (!(o.loading_ramp_strain >= 0 && o.loading_ramp_strain < 0.5 * o.snapshot_strain))
    throw std::invalid_argument(fmt::format(
        "micro: --loading-ramp {:g} must be in [0, half of --strain {:g}); a fraction, 0.002 = "
        "0.2%",
        o.loading_ramp_strain, o.snapshot_strain));
  if (!(o.inertial_number > 0 && o.inertial_number < 0.1))
    throw std::invalid_argument(fmt::format(
        "micro: --inertial-number {:g} must be in (0, 0.1); the calibration's default is 8e-4",
        o.inertial_number));
  if (o.cases.empty())
    o.cases = {{100, 0}, {100, 1}, {100, 2}, {100, 3}, {50, 0}, {50, 3}, {200, 0}, {200, 3}};
  fs::create_directories(o.out_dir);
  const int threads = o.threads > 0 ? o.threads : std::max(1u, std::thread::hardware_concurrency());
  const PackingOptions po = PackingOptionsFor(params.clay, o.scale, o.seed, threads);
  const ProgressFn progress = StderrProgress(o.quiet);
  const Packing packing = LoadOrGeneratePacking(
      po, o.cache_dir.empty() ? DefaultCacheDir() : o.cache_dir, progress, nullptr);
  const std::string params_toml = FormatParamsToml(params);
  std::vector<Case> cases;
  for (const auto& [s3, layers] : o.cases) {
    Case c;
    c.sigma3 = s3;
    c.layers = layers;
    TriaxialOptions to;
    to.sigma3 = s3 * 1e3;
    to.layers = layers;
    to.density = params.clay.density;
    to.grid_density = params.geogrid.density;
    to.grid = GridFor(params);
    to.snapshot_strains = {0.0, o.snapshot_strain};
    to.measuring_spheres.clear();
    for (double h : o.sphere_heights) {
      MeasuringSphereSpec m;
      m.height_fraction = h;
      m.radius = 0.5 * o.sphere_diameter;
      to.measuring_spheres.push_back(m);
    }
    to.axial_strain = o.snapshot_strain;
    to.loading_ramp_strain = o.loading_ramp_strain;
    to.target_inertial_number = o.inertial_number;
    to.system.threads = threads;
    const std::string dir = (fs::path(o.out_dir) / c.name()).string();
    const std::string h5 = dir + "/run.h5", settings = CaseSettings(o, s3, layers);
    if (auto done = o.resume ? ResumedCase(h5, settings, params_toml) : std::nullopt) {
      if (!o.quiet)
        std::fprintf(stderr, "micro: case %s done before (%s)\n", c.label().c_str(), h5.c_str());
      c.result = std::move(*done);
      ++summary.cases_resumed;
      cases.push_back(std::move(c));
      continue;
    }
    if (!o.quiet) std::fprintf(stderr, "micro: case %s\n", c.label().c_str());
    c.result = RunTriaxial(packing, ModelFor(params, {}), to, progress);
    ++summary.cases_run;
    fs::create_directories(dir);
    fs::remove(h5);  // a case is done only once its new run.h5 is in place
    WriteCurveCsv(dir + "/curve.csv", c.result);
    WriteSpheresCsv(dir + "/spheres.csv", c.result);
    for (const auto& s : c.result.snapshots) {
      const std::string tag = fmt::format("{:04.1f}pct", 100 * s.axial_strain);
      WriteParticlesVtp(dir + "/particles_" + tag + ".vtp", s);
      WriteContactsVtp(dir + "/contacts_" + tag + ".vtp", s);
    }
    WriteRunH5(h5 + ".part", c.result, params_toml);
    {
      H5File f(h5 + ".part", H5File::kAppend);
      f.Attribute("/", "micro_settings", settings);
    }
    fs::rename(h5 + ".part", h5);
    cases.push_back(std::move(c));
  }

  // Figures 13 and 14: porosity and coordination number per sphere, 0-3
  // layers at 100 kPa.
  const size_t nsph = cases[0].result.curve[0].sphere_porosity.size();
  const char* colors[] = {"#444444", "#1f77b4", "#2ca02c", "#d62728"};
  for (size_t k = 0; k < nsph; ++k)
    for (int what = 0; what < 2; ++what) {
      PlotFigure f;
      f.title = fmt::format("Measuring sphere {} ({}), sigma3 = 100 kPa", k + 1,
                            what == 0 ? "porosity" : "coordination number");
      f.xlabel = "axial strain (%)";
      f.ylabel = what == 0 ? "porosity" : "coordination number";
      for (const Case& c : cases) {
        if (c.sigma3 != 100) continue;
        PlotSeries s{c.label(), {}, {}, "lines", colors[c.layers % 4]};
        for (const auto& p : c.result.curve) {
          s.x.push_back(100 * p.axial_strain);
          s.y.push_back(what == 0 ? p.sphere_porosity[k] : p.sphere_coordination[k]);
        }
        f.series.push_back(s);
      }
      RenderFigure(f, o.out_dir,
                   fmt::format("{}_sphere{}", what == 0 ? "porosity" : "coordination", k + 1));
    }
  // Figures 15-17: force chains on one colour scale per figure group.
  const double rmax = *std::max_element(packing.radius.begin(), packing.radius.end());
  const double half = 1.5 * rmax;
  auto fmax_of = [&](const std::vector<const Case*>& group) {
    std::vector<double> f;
    for (const Case* c : group)
      for (double v : SnapshotAt(c->result, 1.0)->fn) f.push_back(v);
    std::sort(f.begin(), f.end());
    return f.empty() ? 1.0 : f[static_cast<size_t>(0.99 * (f.size() - 1))];
  };
  std::vector<const Case*> g15, g16, g17;
  for (const Case& c : cases) {
    if (c.sigma3 == 100) g15.push_back(&c);
    if (c.layers == 0) g16.push_back(&c);
    if (c.layers == 3) g17.push_back(&c);
  }
  const double f15 = fmax_of(g15), f16 = fmax_of(g16), f17 = fmax_of(g17);
  for (const Case* c : g15)
    ForceChainFigure(*c, o.out_dir, "chains_100kPa_L" + std::to_string(c->layers), f15, half);
  for (const Case* c : g16)
    ForceChainFigure(*c, o.out_dir, fmt::format("chains_plain_{:g}kPa", c->sigma3), f16, half);
  for (const Case* c : g17)
    ForceChainFigure(*c, o.out_dir, fmt::format("chains_3layers_{:g}kPa", c->sigma3), f17, half);
  for (const Case* c : g15)
    DisplacementFigure(*c, o.out_dir, "displacement_100kPa_L" + std::to_string(c->layers), half);

  // The study's claims against demcal's numbers.
  std::ofstream md(o.out_dir + "/report.md");
  md << "# Particle-scale analysis (seed study Section 3.3-3.4)\n\n"
     << "Scale " << o.scale << " (" << packing.size() << " particles in the packing), seed "
     << o.seed
     << fmt::format(
            "; the platens start from rest over {:g}% strain, loaded at inertial number {:g}",
            100 * o.loading_ramp_strain, o.inertial_number)
     << ". Each case folder holds curve.csv, spheres.csv, run.h5 and VTK files "
        "(particles_*.vtp, contacts_*.vtp) for ParaView.\n\n";
  md << "| case | peak q (kPa) | mean contact force at " << 100 * o.snapshot_strain
     << "% (N) | peak rib tension (kN/m) |\n|---|---|---|---|\n";
  std::map<std::pair<double, int>, double> mean_force;
  for (const Case& c : cases) {
    const ParticleSnapshot* s = SnapshotAt(c.result, 1.0);
    double sum = 0;
    size_t n = 0;
    for (double f : s->fn)
      if (f > 0) {
        sum += f;
        ++n;
      }
    mean_force[{c.sigma3, c.layers}] = n ? sum / n : 0;
    md << "| " << c.label() << " | " << fmt::format("{:.1f}", c.result.peak_deviator / 1e3) << " | "
       << fmt::format("{:.3f}", mean_force[{c.sigma3, c.layers}]) << " | "
       << fmt::format("{:.2f}", c.result.peak_grid_tension / 1e3) << " |\n";
  }
  // Porosity fluctuation and coordination number per sphere and layer count.
  std::map<int, std::vector<double>> pstd, cmean;
  for (const Case& c : cases) {
    if (c.sigma3 != 100) continue;
    for (size_t k = 0; k < nsph; ++k) {
      std::vector<double> pv, cv;
      for (const auto& p : c.result.curve) {
        pv.push_back(p.sphere_porosity[k]);
        cv.push_back(p.sphere_coordination[k]);
      }
      pstd[c.layers].push_back(Std(pv));
      double m = 0;
      for (double v : cv) m += v / cv.size();
      cmean[c.layers].push_back(m);
    }
  }
  md << "\n## Measuring spheres at 100 kPa (1 = top ... 4 = bottom)\n\n"
     << "| layers | porosity s.d. over strain, spheres 1-4 | mean coordination number, spheres 1-4 "
        "|\n|---|---|---|\n";
  for (const auto& [l, v] : pstd) {
    md << "| " << l << " |";
    for (double x : v) md << fmt::format(" {:.4f}", x);
    md << " |";
    for (double x : cmean[l]) md << fmt::format(" {:.2f}", x);
    md << " |\n";
  }
  md << "\n## The study's claims\n\n| claim | demcal | verdict |\n|---|---|---|\n";
  if (pstd.count(0) && pstd.count(3)) {
    std::vector<double> red;
    for (size_t k = 0; k < nsph; ++k) red.push_back(1 - pstd[3][k] / std::max(1e-12, pstd[0][k]));
    const bool all = std::all_of(red.begin(), red.end(), [](double r) { return r > 0; });
    const double ends = std::max(red.front(), red.back());
    const double middle = std::max(red[1], red[2]);
    md << "| reinforcement reduces the porosity fluctuation, most in the end spheres 1 and 4 | "
       << fmt::format("reduction 3 vs 0 layers: {:.0f}% / {:.0f}% / {:.0f}% / {:.0f}%",
                      100 * red[0], 100 * red[1], 100 * red[2], 100 * red[3])
       << " | "
       << (all && ends > middle ? "agrees"
           : all                ? "partly: reduced, but not most at the ends"
                                : "disagrees")
       << " |\n";
    std::vector<double> rise;
    for (size_t k = 0; k < nsph; ++k) rise.push_back(cmean[3][k] - cmean[0][k]);
    const bool up = std::all_of(rise.begin(), rise.end(), [](double r) { return r > 0; });
    const bool mid = std::max(rise[1], rise[2]) > std::max(rise[0], rise[3]);
    md << "| C_n rises with reinforcement, most in spheres 2 and 3 | "
       << fmt::format("C_n(3) - C_n(0): {:+.2f} / {:+.2f} / {:+.2f} / {:+.2f}", rise[0], rise[1],
                      rise[2], rise[3])
       << " | "
       << (up && mid ? "agrees"
           : up      ? "partly: rises, but not most in 2-3"
           : mid     ? "partly: rises most in 2-3, but not in every sphere"
                     : "disagrees")
       << " |\n";
  }
  // Large force chains near the grids and along the axis (3 layers, 100 kPa).
  for (const Case& c : cases) {
    if (c.sigma3 != 100 || c.layers != 3) continue;
    const ParticleSnapshot* s = SnapshotAt(c.result, 1.0);
    std::unordered_map<uint32_t, size_t> at;
    for (size_t i = 0; i < s->tag.size(); ++i) at[s->tag[i]] = i;
    std::vector<double> sorted = s->fn;
    std::sort(sorted.begin(), sorted.end());
    const double top = sorted[static_cast<size_t>(0.9 * (sorted.size() - 1))];
    double zmin = 1e9, zmax = -1e9, rw = 0;
    for (size_t i = 0; i < s->x.size(); ++i) {
      zmin = std::min(zmin, s->z[i] - s->radius[i]);
      zmax = std::max(zmax, s->z[i] + s->radius[i]);
      rw = std::max(rw, std::hypot(s->x[i], s->y[i]) + s->radius[i]);
    }
    size_t all = 0, all_near = 0, all_axis = 0, big = 0, big_near = 0, big_axis = 0;
    for (size_t k = 0; k < s->fn.size(); ++k) {
      const size_t i = at.at(s->tag_i[k]), j = at.at(s->tag_j[k]);
      const double z = 0.5 * (s->z[i] + s->z[j]);
      const double r = std::hypot(0.5 * (s->x[i] + s->x[j]), 0.5 * (s->y[i] + s->y[j]));
      bool near = false;
      for (int l = 1; l <= 3; ++l)
        near = near || std::fabs(z - (zmin + (zmax - zmin) * l / 4.0)) < 2 * rmax;
      const bool axis = r < rw / 3;
      ++all;
      all_near += near;
      all_axis += axis;
      if (s->fn[k] >= top) {
        ++big;
        big_near += near;
        big_axis += axis;
      }
    }
    const double cn = (double(big_near) / big) / (double(all_near) / all);
    const double ca = (double(big_axis) / big) / (double(all_axis) / all);
    md << "| large force chains concentrate near the grids and along the axis (3 layers) | "
       << fmt::format(
              "share of the top-10% forces within 2 R_max of a grid / share of all contacts there: "
              "{:.2f}; within R/3 of the axis: {:.2f}",
              cn, ca)
       << " | "
       << (cn > 1.05 && ca > 1.05     ? "agrees"
           : (cn > 1.05 || ca > 1.05) ? "partly"
                                      : "disagrees")
       << " |\n";
  }
  for (int l : {0, 3}) {
    std::vector<double> f;
    for (double s3 : {50.0, 100.0, 200.0})
      if (mean_force.count({s3, l})) f.push_back(mean_force[{s3, l}]);
    if (f.size() == 3)
      md << "| contact force rises with sigma3 (" << (l == 0 ? "plain" : "3 layers") << ") | "
         << fmt::format("mean normal force at 50/100/200 kPa: {:.3f} / {:.3f} / {:.3f} N", f[0],
                        f[1], f[2])
         << " | " << (f[0] < f[1] && f[1] < f[2] ? "agrees" : "disagrees") << " |\n";
  }
  md << "\nWhere demcal disagrees with the study, that is a result: these runs use the "
        "parameters given (uncalibrated defaults unless --params is passed).\n\n"
     << "Figures: porosity_sphereK.png and coordination_sphereK.png (Figures 13-14), "
        "chains_100kPa_L*.png (Figure 15), chains_plain_*kPa.png (16), chains_3layers_*kPa.png "
        "(17), displacement_100kPa_L*.png.\n";
  return summary;
}

}  // namespace demcal
