// The demcal command line: one program, one subcommand per job.
#include <fmt/format.h>

#include <CLI/CLI.hpp>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <thread>

#include "kernel/effects/effect.h"
#include "kernel/tensile_protocol.h"
#include "kernel/triaxial_protocol.h"
#include "objectives/seed_study.h"
#include "runs/calibration/calibration_driver.h"
#include "runs/calibration/synthetic_lab.h"
#include "runs/campaign/campaign_runner.h"
#include "runs/diagnosis/diagnosis_driver.h"
#include "runs/diagnosis/diagnosis_selftest.h"
#include "runs/effect_spec.h"
#include "runs/gnuplot_figure.h"
#include "runs/lab_analysis.h"
#include "runs/lab_files.h"
#include "runs/micro_study.h"
#include "runs/packing_cache.h"
#include "runs/params_file.h"
#include "runs/progress.h"
#include "runs/toml_input.h"
#include "runs/triaxial_output.h"
#include "runs/triaxial_setup.h"
#include "runs/units.h"

namespace demcal {
namespace {

// Options shared by every subcommand that builds a triaxial specimen.
struct SpecimenArgs {
  double sigma3_kpa = 100;
  double scale = 1.5;
  double strain = 0.15;
  double rate = 0;
  double inertial = 8e-4;
  double ramp = 0;
  std::string params;
  std::vector<std::string> effects;
  uint64_t seed = 1;
  int threads = 0;
  double mass_scale = 1;
  double timestep = 0;
  double safety = 0.8;
  double max_particle_steps = TriaxialOptions{}.max_particle_steps;
  double seating_kpa = 10;
  double diameter_mm = 61.8, height_mm = 125, rmin_mm = 0.4, rmax_mm = 1.8;
  std::string cache = DefaultCacheDir();
  std::vector<double> snapshots = {0.15};
  bool quiet = false;
  bool no_plots = false;
  int layers = 0;
  bool no_grid_mass_scaling = false;

  void Add(CLI::App* app, bool full) {
    app->add_option("--sigma3", sigma3_kpa, "confining pressure [kPa]")->capture_default_str();
    app->add_option("--scale", scale,
                    "particle-size scale factor (1 = seed study, ~26,000 particles; 1.5 = ~7,800; "
                    "3 = ~1,000)")
        ->capture_default_str();
    app->add_option("--strain", strain, "axial strain at the end of loading [-, fraction]")
        ->capture_default_str();
    app->add_option("--rate", rate, "axial strain rate [1/s]; 0 = from --inertial-number")
        ->capture_default_str();
    app->add_option("--inertial-number", inertial,
                    "inertial number I = rate d / sqrt(sigma3/rho) that sets the default rate "
                    "(quasi-static below 1e-3)")
        ->capture_default_str();
    app->add_option("--loading-ramp", ramp,
                    "axial strain over which the platens' speed rises from rest [-, fraction]; "
                    "0 = full speed at once (a stress wave of ~rho c v at fine scales)")
        ->capture_default_str();
    app->add_option("--params", params,
                    "TOML file of micro-parameters ([clay] section, SI units or unit strings)");
    app->add_option("--effect", effects,
                    "switch on an effect, NAME:PARAM=VALUE[,PARAM=VALUE] (repeatable; "
                    "see 'demcal effects')");
    app->add_option("--diameter", diameter_mm, "specimen diameter [mm]")->capture_default_str();
    app->add_option("--height", height_mm, "specimen height [mm]")->capture_default_str();
    app->add_option("--radius-min", rmin_mm, "smallest particle radius before --scale [mm]")
        ->capture_default_str();
    app->add_option("--radius-max", rmax_mm, "largest particle radius before --scale [mm]")
        ->capture_default_str();
    app->add_option("--seed", seed, "packing seed")->capture_default_str();
    app->add_option("--layers", layers, "geogrid layers at equal spacing (0 = plain soil, max 10)")
        ->capture_default_str();
    app->add_flag("--no-grid-mass-scaling", no_grid_mass_scaling,
                  "keep the grid's real inertia (the stiff grid bonds then set a small time step)");
    app->add_option("--threads", threads, "OpenMP threads; 0 = all cores")->capture_default_str();
    app->add_option("--mass-scale", mass_scale,
                    "density scaling of the inertial mass [-] (raises dt by its square root)")
        ->capture_default_str();
    app->add_option("--timestep", timestep, "fixed time step [s]; 0 = automatic")
        ->capture_default_str();
    app->add_option("--max-particle-steps", max_particle_steps,
                    "refuse a test whose loading needs more particle-steps than this (1e11 is "
                    "about 8 h on one thread); 0 = no limit")
        ->capture_default_str();
    app->add_option("--timestep-safety", safety, "dt = safety * critical dt, in (0, 1]")
        ->capture_default_str();
    app->add_option("--seating", seating_kpa,
                    "isotropic seating stress of the packing, before bonding [kPa]")
        ->capture_default_str();
    app->add_option("--cache", cache, "folder of cached packings")->capture_default_str();
    if (full) app->add_flag("--no-plots", no_plots, "no PNG/SVG figures");
    if (full)
      app->add_option("--snapshot-strains", snapshots,
                      "axial strains at which particles and contacts are stored in run.h5")
          ->capture_default_str();
    app->add_flag("--quiet", quiet, "no progress on stderr");
  }

  ParamsFile Params() const { return params.empty() ? ParamsFile{} : ReadParamsFile(params); }

  int Threads() const {
    return threads > 0 ? threads : std::max(1u, std::thread::hardware_concurrency());
  }

  PackingOptions Packing(const MicroParameters& clay) const {
    PackingOptions o = PackingOptionsFor(clay, scale, seed, Threads());
    o.geometry.diameter = diameter_mm * 1e-3;
    o.geometry.height = height_mm * 1e-3;
    o.geometry.radius_min = rmin_mm * 1e-3;
    o.geometry.radius_max = rmax_mm * 1e-3;
    o.seating_stress = seating_kpa * 1e3;
    return o;
  }

  TriaxialOptions Triaxial(const MicroParameters& clay) const {
    TriaxialOptions o;
    o.sigma3 = sigma3_kpa * 1e3;
    o.axial_strain = strain;
    o.strain_rate = rate;
    o.target_inertial_number = inertial;
    o.loading_ramp_strain = ramp;
    o.density = clay.density;
    o.snapshot_strains = snapshots;
    for (double& s : o.snapshot_strains) s = std::min(s, strain);
    o.layers = layers;
    o.grid_mass_scaling = !no_grid_mass_scaling;
    o.system.threads = Threads();
    o.system.mass_scale = mass_scale;
    o.system.timestep = timestep;
    o.system.timestep_safety = safety;
    o.max_particle_steps = max_particle_steps;
    return o;
  }

  PhysicsModel Model(const ParamsFile& p) const {
    PhysicsModel m = ReinforcedModel(p.clay, p.geogrid, p.grid_soil_friction);
    std::vector<EffectRequest> req = p.effects;
    for (const auto& e : effects) req.push_back(ParseEffectSpec(e));
    ApplyEffects(req, m);
    return m;
  }
};

// record_points: curve points over the loading (the bench records few, so it
// times the time step rather than the recording).
TriaxialResult RunSpecimen(const SpecimenArgs& a, const ParamsFile& params, double* pack_time,
                           bool* cached, int record_points = 300) {
  const ProgressFn progress = StderrProgress(a.quiet);
  const PackingOptions po = a.Packing(params.clay);
  const PhysicsModel model = a.Model(params);  // validate before packing
  TriaxialOptions to = a.Triaxial(params.clay);
  to.grid_density = params.geogrid.density;
  to.grid = GridFor(params);
  to.record_points = record_points;
  std::string err;
  if (!po.IsValid(&err) || !to.IsValid(&err)) throw std::invalid_argument(err);
  const std::vector<std::string> specimen_warnings = po.Warnings();
  if (!a.quiet)
    for (const auto& w : specimen_warnings) std::fprintf(stderr, "warning: %s\n", w.c_str());
  const auto t0 = std::chrono::steady_clock::now();
  const Packing packing = LoadOrGeneratePacking(po, a.cache, progress, cached);
  *pack_time = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  if (!a.quiet)
    std::fprintf(stderr, "packing: %zu particles, %s (%.1f s)\n", packing.size(),
                 *cached ? "from cache" : "generated", *pack_time);
  TriaxialResult r = RunTriaxial(packing, model, to, progress);
  for (const auto& w : r.warnings) std::fprintf(stderr, "warning: %s\n", w.c_str());
  r.warnings.insert(r.warnings.begin(), specimen_warnings.begin(), specimen_warnings.end());
  return r;
}

int CmdTriaxial(const SpecimenArgs& a, const std::string& out) {
  const ParamsFile params = a.Params();
  double pack_time = 0;
  bool cached = false;
  const TriaxialResult r = RunSpecimen(a, params, &pack_time, &cached);
  std::filesystem::create_directories(out);
  WriteCurveCsv(out + "/curve.csv", r);
  WriteSpheresCsv(out + "/spheres.csv", r);
  nlohmann::json j = SummaryJson(r);
  j["seed"] = a.seed;
  j["sigma3_kPa"] = a.sigma3_kpa;
  j["scale"] = a.scale;
  j["packing_from_cache"] = cached;
  j["packing_wall_time_s"] = pack_time;
  j["effects"] = a.effects;
  j["layers"] = a.layers;
  std::ofstream(out + "/summary.json") << j.dump(2) << "\n";
  WriteRunH5(out + "/run.h5", r, FormatParamsToml(params));
  if (!a.no_plots)
    WriteTriaxialPlots(out, r,
                       fmt::format("Triaxial test, σ3 = {:g} kPa, {} particles, seed {}",
                                   a.sigma3_kpa, r.particles, a.seed));
  std::printf(
      "triaxial: sigma3 %.0f kPa, %zu particles, peak q %.1f kPa at %.2f%% strain, "
      "%.2e particle-steps/s on %d threads, %.1f s (+%.1f s packing)\n",
      a.sigma3_kpa, r.particles, r.peak_deviator / 1e3, 100 * r.axial_strain_at_peak,
      r.particle_steps_per_s, r.threads, r.wall_time_s, pack_time);
  std::printf("results: %s/curve.csv, %s/summary.json, %s/run.h5%s\n", out.c_str(), out.c_str(),
              out.c_str(), a.no_plots ? "" : ", curve.png/svg, volumetric.png/svg");
  return 0;
}

int CmdBench(SpecimenArgs a, double particles, bool json, const std::string& export_path) {
  // Pick the scale that gives about the requested number of particles.
  if (particles > 0) {
    SpecimenGeometry g;
    a.scale = std::cbrt(g.ExpectedParticles(0.45) / particles);
  }
  a.snapshots.clear();
  if (!export_path.empty()) a.snapshots = {0.0};
  a.quiet = a.quiet || json;
  const ParamsFile params = a.Params();
  double pack_time = 0;
  bool cached = false;
  const TriaxialResult r = RunSpecimen(a, params, &pack_time, &cached, 10);
  const StageSummary& shear = r.stages.back();
  if (!export_path.empty()) {
    // The consolidated specimen, for peer codes (runs/bench_peers.sh).
    const ParticleSnapshot& s = r.snapshots.at(0);
    std::FILE* f = std::fopen(export_path.c_str(), "w");
    if (!f) throw std::runtime_error("cannot write " + export_path);
    std::fprintf(f, "# z_bottom %.17g height %.17g radius %.17g timestep %.17g rate %.17g\n",
                 r.specimen_z_bottom, r.specimen_height, 0.5 * r.specimen_diameter, r.timestep,
                 r.strain_rate);
    for (size_t i = 0; i < s.x.size(); ++i)
      std::fprintf(f, "%.17g %.17g %.17g %.17g\n", s.x[i], s.y[i], s.z[i], s.radius[i]);
    std::fclose(f);
  }
  const double ps = r.particles * static_cast<double>(shear.steps) / shear.wall_time_s;
  if (json) {
    nlohmann::json j = {{"particles", r.particles},
                        {"contacts_per_particle", r.contacts_per_particle},
                        {"threads", r.threads},
                        {"steps", shear.steps},
                        {"wall_time_s", shear.wall_time_s},
                        {"particle_steps_per_s", ps},
                        {"timestep_s", r.timestep},
                        {"listed_pairs_per_particle", r.listed_pairs_per_particle},
                        {"neighbor_builds", r.neighbor_builds},
                        {"scale", a.scale}};
    std::printf("%s\n", j.dump().c_str());
  } else {
    std::printf(
        "bench: %zu particles (scale %.3f), %.2f contacts/particle, %.2f listed pairs/particle, "
        "%llu neighbour builds, %d threads: %llu shear steps in %.2f s = %.3e particle-steps/s\n",
        r.particles, a.scale, r.contacts_per_particle, r.listed_pairs_per_particle,
        static_cast<unsigned long long>(r.neighbor_builds), r.threads,
        static_cast<unsigned long long>(shear.steps), shear.wall_time_s, ps);
  }
  return 0;
}

std::vector<double> NumberList(const std::string& text, const std::string& what) {
  std::vector<double> out;
  std::stringstream ss(text);
  std::string item;
  while (std::getline(ss, item, ',')) {
    char* end = nullptr;
    const double v = std::strtod(item.c_str(), &end);
    if (item.empty() || *end != '\0')
      throw std::invalid_argument(what + ": '" + item + "' is not a number (give e.g. 50,100,200)");
    out.push_back(v);
  }
  return out;
}

// The lab-file options of calibrate, diagnose and analyze-lab: one reader for
// all three (objectives/lab_import.h).
struct LabArgs {
  std::vector<std::string> paths;
  std::string sigma3, layers, columns, q_offset = "keep";
  double q_tolerance = 0;

  void Add(CLI::App* app) {
    app->add_option("--lab", paths,
                    "lab CSV (repeatable: the files' tests are merged; default: the embedded "
                    "seed-study curves)");
    app->add_option("--sigma3", sigma3,
                    "confining pressure of --lab files without a sigma3_kPa column [kPa]: one "
                    "for all files, or a comma list, one per file");
    app->add_option("--layers", layers,
                    "geogrid layers of --lab files without a layers column (default 0): one, "
                    "or one per file");
    app->add_option("--columns", columns,
                    "map the file's headers: \"axial_strain=Axial strain (%),"
                    "deviator_stress_kPa=Deviator (kPa)\" (units from the header's brackets)");
    app->add_option("--q-tolerance", q_tolerance,
                    "q below zero read as a load-cell offset up to this much [kPa]; 0 = the "
                    "largest of 2% of the test's peak, 5% of sigma3 and 3 x its noise s.d.")
        ->capture_default_str();
    app->add_option("--q-offset", q_offset,
                    "keep: q as recorded; subtract: minus the first reading's q")
        ->check(CLI::IsMember({"keep", "subtract"}))
        ->capture_default_str();
  }

  LabFiles Files() const {
    LabFiles f;
    f.paths = paths;
    if (!sigma3.empty()) f.sigma3_kpa = NumberList(sigma3, "--sigma3");
    if (!layers.empty())
      for (double v : NumberList(layers, "--layers")) {
        if (v != std::floor(v)) throw std::invalid_argument("--layers: whole numbers of layers");
        f.layers.push_back(static_cast<int>(v));
      }
    if (!columns.empty()) f.import.columns = ParseColumnMap(columns);
    f.import.negative_q_tolerance_kpa = q_tolerance;
    f.import.q_offset = q_offset == "subtract" ? QOffset::kSubtract : QOffset::kKeep;
    return f;
  }
};

// Loads the recordings and says on stderr what the import changed.
LabData LoadLab(const LabFiles& files, bool quiet) {
  LabData lab = LoadLabData(files);
  if (!quiet)
    for (const auto& w : lab.warnings) std::fprintf(stderr, "lab data: %s\n", w.c_str());
  return lab;
}

int CmdAnalyzeLab(const LabArgs& lab_args, const std::string& out, bool plots) {
  const LabData lab = LoadLab(lab_args.Files(), false);
  const nlohmann::json j = AnalyzeLab(lab, out, plots);
  // NaN is null in JSON: a figure the data do not give.
  auto num = [](const nlohmann::json& v) { return v.is_number() ? v.get<double>() : NAN; };
  std::printf("analyze-lab: %zu tests from %s\n", lab.tests.size(), lab.source.c_str());
  std::printf("%-7s %9s %9s %7s %7s %7s %9s %9s\n", "layers", "a", "b", "R_f", "K", "n", "c_kPa",
              "phi_deg");
  for (const auto& m : j.value("mohr_coulomb", nlohmann::json::array())) {
    const int layers = m["layers"].get<int>();
    nlohmann::json d = {
        {"a", nullptr}, {"b", nullptr}, {"R_f", nullptr}, {"K", nullptr}, {"n", nullptr}};
    for (const auto& x : j.value("duncan_chang", nlohmann::json::array()))
      if (x["layers"].get<int>() == layers) d = x;
    std::printf("%-7d %9.5f %9.5f %7.3f %7.3f %7.3f %9.2f %9.2f\n", layers, num(d["a"]),
                num(d["b"]), num(d["R_f"]), num(d["K"]), num(d["n"]), num(m["c_kPa"]),
                num(m["phi_deg"]));
  }
  for (const auto& w : j["skipped"])
    std::printf("not computed: %s\n", w.get<std::string>().c_str());
  std::printf(
      "results: %s/duncan_chang.csv, mohr_coulomb.csv, reinforcement_R.csv, "
      "equivalent_confinement.csv, summary.json%s\n",
      out.c_str(), plots ? ", *.png, *.svg" : "");
  return 0;
}

int CmdMakeSeedData(const std::string& out, const std::string& tensile_out) {
  std::ofstream(out) << seed::MakeSeedLabCsv();
  std::ofstream(tensile_out) << seed::MakeSeedTensileCsv();
  std::printf("wrote %s and %s\n", out.c_str(), tensile_out.c_str());
  return 0;
}

struct TensileArgs {
  std::string params, out = "results/tensile";
  int ribs = 5, apertures = 10, threads = 0;
  double rate = 5.0, max_strain = 0.3;
  bool quiet = false, no_plots = false;
};

int CmdTensile(const TensileArgs& a) {
  const ParamsFile params = a.params.empty() ? ParamsFile{} : ReadParamsFile(a.params);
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

struct CalibrateArgs {
  LabArgs lab;
  std::string tensile, config, params, stages;
  double scale = 0;  // 0 = the configuration's
  CalibrationRunOptions run;
  bool no_plots = false;
};

int CmdCalibrate(CalibrateArgs a) {
  CalibrationConfig config =
      a.config.empty()
          ? DefaultCalibrationConfig()
          : ParseCalibrationToml(ReadTextFile(a.config, "calibration config"), a.config);
  if (a.scale > 0) config.scale = a.scale;
  if (!a.params.empty()) SpaceFromParams(ReadParamsFile(a.params), &config.space);
  if (!a.stages.empty()) {
    std::stringstream ss(a.stages);
    std::string item;
    while (std::getline(ss, item, ',')) {
      CheckStageName(config, item);
      a.run.stages.push_back(item);
    }
  }
  std::string err;
  if (!config.IsValid(&err))
    throw std::invalid_argument((a.params.empty() ? config.source : a.params) + ": " + err);
  const LabFiles files = a.lab.Files();
  const LabData lab = LoadLab(files, a.run.quiet);
  const TensileTarget target = LoadTensileTarget(a.tensile);
  a.run.data_identity =
      LabDataIdentity(files) + "\n" +
      (a.tensile.empty() ? SeedTensileCsv() : ReadTextFile(a.tensile, "tensile target file"));
  a.run.report = !a.no_plots;
  const CalibrationSummary s = RunCalibration(config, lab, target, a.run);
  std::printf("calibrate: %d evaluations, %zu DEM runs, %.0f s\n", s.evaluations, s.dem_runs,
              s.wall_time_s);
  for (const auto& st : s.stages)
    std::printf("  stage %-10s objective %.4g -> %.4g, %d evaluations, %zu DEM runs, %.0f s\n",
                st.name.c_str(), st.objective_start, st.objective, st.evaluations, st.dem_runs,
                st.wall_time_s);
  for (const auto& f : s.validation)
    std::printf(
        "  sigma3 %3g kPa, %d layers: RMSE %.1f kPa (%.1f%% of the peak), peak %.1f vs "
        "lab %.1f kPa\n",
        f.sigma3_kpa, f.layers, f.rmse_kpa, 100 * f.rmse_relative, f.peak_sim_kpa, f.peak_lab_kpa);
  std::printf("results: %s/calibrated.toml, summary.json, history.csv, report.md\n",
              a.run.out_dir.c_str());
  return 0;
}

struct SyntheticArgs {
  std::string params, out = "results/synthetic/lab.csv", tensile_out, sigma3 = "50,100,200",
                      layers = "0,1,2,3", seeds = "101";
  std::vector<std::string> effects;
  SyntheticLabOptions o;
};

int CmdSyntheticLab(SyntheticArgs a) {
  const ParamsFile truth = a.params.empty() ? ParamsFile{} : ReadParamsFile(a.params);
  a.o.sigma3_kpa = NumberList(a.sigma3, "--sigma3");
  a.o.layers.clear();
  for (double v : NumberList(a.layers, "--layers")) a.o.layers.push_back(static_cast<int>(v));
  a.o.seeds.clear();
  for (double v : NumberList(a.seeds, "--seeds")) a.o.seeds.push_back(static_cast<uint64_t>(v));
  for (const auto& e : a.effects) a.o.effects.push_back(ParseEffectSpec(e));
  a.o.tensile = !a.tensile_out.empty();
  const SyntheticLab lab = MakeSyntheticLab(truth, a.o);
  const std::filesystem::path out(a.out);
  if (out.has_parent_path()) std::filesystem::create_directories(out.parent_path());
  {
    std::ofstream f(a.out);
    f << lab.csv;
    if (!f) throw std::runtime_error("cannot write " + a.out);
  }
  if (!a.tensile_out.empty()) {
    std::ofstream f(a.tensile_out);
    f << lab.tensile_csv;
    if (!f) throw std::runtime_error("cannot write " + a.tensile_out);
  }
  std::printf("synthetic lab: %s%s%s\n", a.out.c_str(), a.tensile_out.empty() ? "" : ", ",
              a.tensile_out.c_str());
  return 0;
}

std::vector<std::string> NameList(const std::string& text) {
  std::vector<std::string> out;
  std::stringstream ss(text);
  std::string item;
  while (std::getline(ss, item, ','))
    if (!item.empty()) out.push_back(item);
  return out;
}

std::vector<uint64_t> SeedList(const std::string& text, const std::string& what) {
  std::vector<uint64_t> out;
  for (double v : NumberList(text, what)) {
    if (!(v >= 0) || v != std::floor(v))
      throw std::invalid_argument(what + ": seeds are non-negative integers");
    out.push_back(static_cast<uint64_t>(v));
  }
  return out;
}

struct DiagnoseArgs {
  LabArgs lab;
  std::string params, effects, free, packing_seeds = "1", noise_seeds = "2,3,4,5";
  bool no_plots = false;
  std::vector<std::string> reuse_runs;
  bool no_reuse_runs = false;
  DiagnosisOptions o;
};

void ApplyDiagnoseLists(const DiagnoseArgs& a, DiagnosisOptions* o) {
  o->effects = NameList(a.effects);
  o->free = NameList(a.free);
  o->packing_seeds = SeedList(a.packing_seeds, "--packing-seeds");
  o->noise_seeds = SeedList(a.noise_seeds, "--noise-seeds");
  o->report = !a.no_plots;
}

int CmdDiagnose(DiagnoseArgs a) {
  if (a.params.empty())
    throw std::invalid_argument(
        "diagnose needs --params: the calibrated micro-parameters (calibrated.toml from "
        "demcal calibrate)");
  ApplyDiagnoseLists(a, &a.o);
  const LabFiles files = a.lab.Files();
  const LabData lab = LoadLab(files, a.o.quiet);
  const std::string params_text = ReadTextFile(a.params, "params file");
  const ParamsFile params = ParseParamsToml(params_text, a.params);
  // A params file must describe what the recordings contain: reinforced
  // tests need the calibrated grid and grid-soil friction, not defaults.
  const toml::table t = ParseTomlOrThrow(params_text, a.params);
  const bool reinforced =
      std::any_of(lab.tests.begin(), lab.tests.end(), [](const auto& r) { return r.layers > 0; });
  if (!t.contains("clay"))
    throw std::invalid_argument(a.params +
                                ": no [clay] section; the params file does not match "
                                "a calibration (use calibrated.toml from demcal calibrate)");
  if (reinforced && (!t.contains("interface") || !t.contains("geogrid")))
    throw std::invalid_argument(
        a.params +
        ": the lab data has reinforced tests but the params file has no [geogrid] "
        "and [interface] sections; it does not match these recordings (calibrate "
        "with the reinforced tests, or drop them from the lab file)");
  a.o.data_identity = LabDataIdentity(files) + "\n" + params_text;
  // By default the journal beside calibrated.toml (the calibration's) is
  // offered: its validation and robustness runs are the base and noise-seed
  // runs here (the diagnosis pins the file's values, so the keys match:
  // docs/diagnosis.md, "Runs the calibration made").
  if (a.no_reuse_runs && !a.reuse_runs.empty())
    throw std::invalid_argument("give --reuse-runs or --no-reuse-runs, not both");
  a.o.reuse_journals = a.reuse_runs;
  if (a.reuse_runs.empty() && !a.no_reuse_runs) {
    const auto beside = std::filesystem::path(a.params).parent_path() / "journal.csv";
    if (std::filesystem::exists(beside))
      a.o.reuse_journals.push_back(beside.string());
    else if (!a.o.quiet)
      std::fprintf(stderr,
                   "diagnose: no journal.csv beside %s: every run is made here (the "
                   "journal of the calibration that wrote it would serve its validation "
                   "and robustness runs; --reuse-runs FILE names one)\n",
                   a.params.c_str());
  }
  const DiagnosisSummary s = RunDiagnosis(lab, params, a.o);
  std::printf(
      "diagnose: %d evaluations, %zu DEM runs (%zu from the journal, %zu of them reused "
      "from another journal), %.0f s\n",
      s.evaluations, s.dem_runs, s.journal_hits, s.imported_runs, s.wall_time_s);
  for (size_t k = 0; k < s.ranking.size() && k < 8; ++k)
    std::printf("  %zu. %-24s LM %9.3g  p %.2g  explained %3.0f%%%s\n", k + 1,
                s.ranking[k].effect.c_str(), s.ranking[k].statistic, s.ranking[k].p_value,
                100 * s.ranking[k].explained_fraction,
                s.ranking[k].admissible ? "" : "  (not admissible)");
  std::printf("verdict: %s\n", s.plain_words.c_str());
  std::printf("results: %s/diagnosis.json, report.md, params_after.toml\n", a.o.out_dir.c_str());
  return 0;
}

struct SelftestArgs {
  std::string params, effects, sigma3 = "50,200", layers = "0,2", candidates, free,
                               packing_seeds = "1", noise_seeds = "2,3,4,5", truth_seeds = "101";
  bool no_null = false, no_calibrate = false, no_plots = false;
  SelftestOptions o;
};

int CmdSelftest(SelftestArgs a) {
  if (!a.params.empty()) a.o.truth = ReadParamsFile(a.params);
  DiagnoseArgs d;
  d.effects = a.candidates;
  d.free = a.free;
  d.packing_seeds = a.packing_seeds;
  d.noise_seeds = a.noise_seeds;
  d.no_plots = a.no_plots;
  ApplyDiagnoseLists(d, &a.o.diagnosis);
  a.o.effects = NameList(a.effects);
  a.o.sigma3_kpa = NumberList(a.sigma3, "--sigma3");
  a.o.layers.clear();
  for (double v : NumberList(a.layers, "--layers")) a.o.layers.push_back(static_cast<int>(v));
  a.o.truth_seeds = SeedList(a.truth_seeds, "--truth-seeds");
  a.o.null_case = !a.no_null;
  a.o.calibrate = !a.no_calibrate;
  const SelftestSummary s = RunDiagnosisSelftest(a.o);
  std::printf("diagnose-selftest: %d of %zu cases pass, %.0f s\n", s.passed, s.cases.size(),
              s.wall_time_s);
  for (const auto& c : s.cases)
    std::printf("  %-24s named %-24s RMSE %6.2f -> %6.2f kPa  %s\n",
                c.concealed.empty() ? "(none)" : c.concealed.c_str(),
                c.named.empty() ? "(nothing)" : c.named.c_str(), c.rmse_before_kpa,
                c.rmse_after_kpa, c.passed ? "pass" : "FAIL");
  std::printf("results: %s/selftest.md, selftest.json\n", a.o.out_dir.c_str());
  return s.passed == static_cast<int>(s.cases.size()) ? 0 : 3;
}

int CmdCampaign(const std::string& file, CampaignOptions o) {
  const CampaignSpec spec = ParseCampaignToml(ReadTextFile(file, "campaign file"), file);
  const CampaignSummary s = MpiAvailable() ? RunCampaignMpi(spec, o) : RunCampaignLocal(spec, o);
  if (s.ranks > 1 && s.total == 0) return 0;  // a worker rank
  std::printf(
      "campaign %s: %zu runs (%zu already done, %zu run now, %zu failed) in %.3f s on %d "
      "rank(s) x %d worker(s)\n",
      spec.name.c_str(), s.total, s.already_done, s.ran, s.failed, s.wall_time_s, s.ranks,
      s.workers);
  std::printf("results: %s/results.csv, results.h5, report.md, journal.csv\n", o.out_dir.c_str());
  return 0;
}

int CmdEffects(bool json) {
  if (json) {
    nlohmann::json list = nlohmann::json::array();
    for (const auto& e : EffectTable()) {
      nlohmann::json params = nlohmann::json::array();
      for (const auto& p : e.parameters)
        params.push_back({{"name", p.name},
                          {"unit", p.unit},
                          {"neutral", p.neutral},
                          {"lower", p.lower},
                          {"upper", p.upper},
                          {"typical", p.typical},
                          {"description", p.description}});
      list.push_back({{"name", e.name},
                      {"description", e.description},
                      {"geogrid_only", e.geogrid_only},
                      {"parameters", params}});
    }
    std::printf("%s\n", list.dump(2).c_str());
    return 0;
  }
  for (const auto& e : EffectTable()) {
    std::printf("%s%s\n  %s\n", e.name.c_str(),
                e.geogrid_only ? " (acts between grid and soil only: not run on plain tests)" : "",
                e.description.c_str());
    for (const auto& p : e.parameters)
      std::printf("  - %s [%s]: neutral %g, bounds [%g, %g], typical %g; %s\n", p.name.c_str(),
                  p.unit.c_str(), p.neutral, p.lower, p.upper, p.typical, p.description.c_str());
  }
  return 0;
}

}  // namespace
}  // namespace demcal

int main(int argc, char** argv) {
  using namespace demcal;
  CLI::App app{
      "demcal: DEM triaxial kernel for geogrid-reinforced clay, calibrated against lab tests"};
  app.require_subcommand(1);

  SpecimenArgs tri;
  std::string tri_out = "results/triaxial";
  CLI::App* t = app.add_subcommand("triaxial", "run one consolidated triaxial test");
  tri.Add(t, true);
  t->add_option("--out", tri_out, "output folder")->capture_default_str();

  SpecimenArgs bench;
  bench.strain = 0.02;
  double particles = 0;
  bool bench_json = false;
  CLI::App* b = app.add_subcommand(
      "bench", "time the shear phase of a consolidated, bonded specimen (particle-steps/s)");
  bench.Add(b, false);
  b->add_option("--particles", particles,
                "approximate particle count (overrides --scale); 0 = use --scale")
      ->capture_default_str();
  b->add_flag("--json", bench_json, "print one JSON object");
  std::string bench_export;
  b->add_option("--export-packing", bench_export,
                "write the consolidated specimen (x y z r per line, SI) for peer codes");

  TensileArgs ten;
  CLI::App* tn = app.add_subcommand(
      "tensile", "wide-width tensile test of a geogrid strip (ribs clamped at both ends)");
  tn->add_option("--params", ten.params, "TOML micro-parameters ([geogrid] section)");
  tn->add_option("--ribs", ten.ribs, "longitudinal ribs (width = ribs x 20 mm)")
      ->capture_default_str();
  tn->add_option("--apertures", ten.apertures, "strip length in 20 mm apertures")
      ->capture_default_str();
  tn->add_option("--rate", ten.rate, "strain rate of the clamps [1/s]")->capture_default_str();
  tn->add_option("--max-strain", ten.max_strain, "stop here if the strip has not failed [-]")
      ->capture_default_str();
  tn->add_option("--threads", ten.threads, "OpenMP threads; 0 = all cores")->capture_default_str();
  tn->add_option("--out", ten.out, "output folder")->capture_default_str();
  tn->add_flag("--quiet", ten.quiet, "no progress on stderr");
  tn->add_flag("--no-plots", ten.no_plots, "no PNG/SVG figure");

  CalibrateArgs cal;
  CLI::App* ca = app.add_subcommand(
      "calibrate",
      "calibrate the micro-parameters to the lab curves and the geogrid target (the main job; "
      "no options = the embedded seed data)");
  cal.lab.Add(ca);
  ca->add_option("--tensile", cal.tensile, "geogrid target CSV (default: PET50-50, 50 kN/m)");
  ca->add_option("--config", cal.config, "calibration TOML (stages, bounds, optimisers)");
  ca->add_option("--params", cal.params, "start values: a TOML micro-parameter file");
  ca->add_option(
      "--stages", cal.stages,
      "comma-separated stages to run (geogrid,clay,cohesion,interface,validation,fullscale or "
      "one the config defines); default: the configuration's");
  ca->add_option("--scale", cal.scale, "particle-size scale of the calibration runs (default 3)");
  ca->add_flag("--resume", cal.run.resume, "continue the journal in --out");
  ca->add_flag("--retry-failed", cal.run.retry_failed,
               "with --resume: run again the runs the journal records as failed (they are "
               "replayed as failed otherwise)");
  ca->add_option("--workers", cal.run.workers, "runs at once; 0 = all cores")
      ->capture_default_str();
  ca->add_option("--cache", cal.run.cache_dir, "folder of cached packings");
  ca->add_option("--out", cal.run.out_dir, "output folder")->capture_default_str();
  ca->add_flag("--quiet", cal.run.quiet, "no progress on stderr");
  ca->add_flag("--no-plots", cal.no_plots, "tables only, no figures or report");

  SyntheticArgs syn;
  CLI::App* sy = app.add_subcommand(
      "synthetic-lab",
      "make recordings with demcal itself (known answers for calibration and diagnosis checks)");
  sy->add_option("--params", syn.params, "the true micro-parameters (TOML)");
  sy->add_option("--sigma3", syn.sigma3, "confining pressures [kPa], comma-separated")
      ->capture_default_str();
  sy->add_option("--layers", syn.layers, "layer counts, comma-separated")->capture_default_str();
  sy->add_option("--seeds", syn.seeds, "packing seeds averaged per test (not the calibration's)")
      ->capture_default_str();
  sy->add_option("--scale", syn.o.scale, "particle-size scale")->capture_default_str();
  sy->add_option("--strain", syn.o.strain, "axial strain at the end [-]")->capture_default_str();
  sy->add_option("--points", syn.o.points, "recorded points per test")->capture_default_str();
  sy->add_option("--noise", syn.o.noise_kpa, "s.d. of Gaussian noise added to q [kPa]")
      ->capture_default_str();
  sy->add_option("--noise-seed", syn.o.noise_seed, "seed of the noise")->capture_default_str();
  sy->add_flag("--volumetric", syn.o.volumetric,
               "also record the volumetric strain (a drained test's volume change)");
  sy->add_option("--noise-volumetric", syn.o.noise_volumetric,
                 "s.d. of Gaussian noise added to the volumetric strain [-]")
      ->capture_default_str();
  sy->add_option("--effect", syn.effects, "switch on an effect, NAME:PARAM=VALUE (repeatable)");
  sy->add_option("--cache", syn.o.cache_dir, "folder of cached packings");
  sy->add_option("--out", syn.out, "lab CSV to write")->capture_default_str();
  sy->add_option("--tensile-out", syn.tensile_out, "also write the geogrid tensile target CSV");
  sy->add_flag("--quiet", syn.o.quiet, "no progress on stderr");

  std::string campaign_file;
  CampaignOptions camp;
  bool camp_no_report = false;
  CLI::App* cp = app.add_subcommand(
      "campaign",
      "run a design of experiments / sensitivity campaign (all local cores, or MPI "
      "ranks under mpirun)");
  cp->add_option("FILE", campaign_file, "campaign TOML file")->required();
  cp->add_option("--out", camp.out_dir, "output folder (journal, tables, report)")
      ->capture_default_str();
  cp->add_flag("--resume", camp.resume, "continue the journal in --out");
  cp->add_option("--workers", camp.workers, "local runs at once; 0 = cores / threads per run")
      ->capture_default_str();
  cp->add_option("--cache", camp.cache_dir, "folder of cached packings");
  cp->add_flag("--quiet", camp.quiet, "no progress on stderr");
  cp->add_flag("--no-report", camp_no_report, "journal and tables only");

  MicroOptions micro;
  std::string micro_params;
  CLI::App* mi = app.add_subcommand(
      "micro",
      "particle-scale analysis of the study's cases: measuring spheres, force chains, "
      "displacements, VTK");
  mi->add_option("--params", micro_params, "TOML micro-parameters (e.g. calibrated.toml)");
  mi->add_option("--scale", micro.scale, "particle-size scale (1 = the study's ~26,000)")
      ->capture_default_str();
  mi->add_option("--seed", micro.seed, "packing seed")->capture_default_str();
  mi->add_option("--threads", micro.threads, "OpenMP threads; 0 = all cores")
      ->capture_default_str();
  mi->add_option("--strain", micro.snapshot_strain, "strain of the force-chain snapshot [-]")
      ->capture_default_str();
  double sphere_diameter_mm = 24;
  mi->add_option("--sphere-heights", micro.sphere_heights,
                 "measuring-sphere centres as fractions of the specimen height, top first")
      ->capture_default_str();
  mi->add_option("--sphere-diameter", sphere_diameter_mm, "measuring-sphere diameter [mm]")
      ->capture_default_str();
  mi->add_option("--out", micro.out_dir, "output folder")->capture_default_str();
  mi->add_option("--cache", micro.cache_dir, "folder of cached packings");
  mi->add_flag("--quiet", micro.quiet, "no progress on stderr");

  DiagnoseArgs dg;
  CLI::App* dgc = app.add_subcommand(
      "diagnose",
      "locate where simulation and recordings differ, name the physics left out, add it, "
      "refit and show the fit improve");
  auto diag_common = [](CLI::App* c, DiagnosisOptions& o, std::string& effects, std::string& free,
                        std::string& pseeds, std::string& nseeds, bool& no_plots) {
    c->add_option("--effects", effects,
                  "candidate effects, comma-separated (default: all; see demcal effects)");
    c->add_option("--free", free,
                  "parameters the calibration fitted, comma-separated (default: the clay "
                  "stage's five + interface.grid_soil_friction with reinforced tests)");
    c->add_option("--scale", o.scale, "particle-size scale (as the calibration ran)")
        ->capture_default_str();
    c->add_option("--strain", o.strain, "axial strain at the end [-]")->capture_default_str();
    c->add_option("--packing-seeds", pseeds, "packing seeds of the model's curves")
        ->capture_default_str();
    c->add_option("--noise-seeds", nseeds, "other packing seeds: the noise floor")
        ->capture_default_str();
    c->add_option("--alpha", o.alpha, "significance of the score test")->capture_default_str();
    c->add_option("--max-effects", o.max_effects, "effects added at most")->capture_default_str();
    c->add_option("--refit-candidates", o.refit_candidates,
                  "significant candidates refitted at each model step, best-ranked first; the "
                  "step takes the lowest BIC (1 = the best-ranked only)")
        ->capture_default_str();
    c->add_option("--ceres-iterations", o.ceres_iterations, "LM iterations of each refit")
        ->capture_default_str();
    c->add_option("--refit-polish", o.polish_iterations,
                  "LM iterations with finite-difference Jacobians at the refit's own point "
                  "after each refit (n + 1 batches each; 0 = none)")
        ->capture_default_str();
    c->add_option("--min-signal-to-chaos", o.min_signal_to_chaos,
                  "a candidate is tested only if its fingerprint is this many times the "
                  "divergence of a 1e-9 move (rms); 0 = no screen")
        ->capture_default_str();
    c->add_option("--prescreen-signal-to-chaos", o.prescreen_signal_to_chaos,
                  "each candidate runs first on the tests at the middle sigma3; under this many "
                  "times the 1e-9 move's divergence there it is not run on the others; 0 = no "
                  "pre-screen")
        ->capture_default_str();
    c->add_flag("!--no-volumetric", o.use_volumetric,
                "compare q only, also where the recordings carry the volumetric strain");
    c->add_flag("!--no-linearised-fingerprints", o.linearised_boundary,
                "finite differences (a second run each) for membrane_restraint and "
                "undrained_pore_pressure too, instead of their response linearised from the "
                "base run");
    c->add_flag("!--no-null-refit", o.null_refit,
                "judge a candidate's refit against the start only, not also against the same "
                "refit without it (halves the model step's cost)");
    c->add_flag("--resume", o.resume, "continue the journal in --out");
    c->add_flag("--retry-failed", o.retry_failed,
                "with --resume: run again the runs the journal records as failed");
    c->add_option("--workers", o.workers, "runs at once; 0 = all cores")->capture_default_str();
    c->add_option("--cache", o.cache_dir, "folder of cached packings");
    c->add_flag("--quiet", o.quiet, "no progress on stderr");
    c->add_flag("--no-plots", no_plots, "JSON and Markdown only, no figures");
  };
  dg.lab.Add(dgc);
  dgc->add_option("--params", dg.params, "calibrated micro-parameters (calibrated.toml)");
  diag_common(dgc, dg.o, dg.effects, dg.free, dg.packing_seeds, dg.noise_seeds, dg.no_plots);
  dgc->add_option("--reuse-runs", dg.reuse_runs,
                  "run journals (journal.csv) whose finished runs are served instead of rerun "
                  "(repeatable; default: the journal beside --params, if there is one)");
  dgc->add_flag("--no-reuse-runs", dg.no_reuse_runs,
                "make every run here, even with a journal beside --params");
  dgc->add_option("--out", dg.o.out_dir, "output folder")->capture_default_str();

  SelftestArgs st;  // its diagnosis defaults (scale 4, 10 refit iterations): SelftestOptions
  CLI::App* stc = app.add_subcommand(
      "diagnose-selftest",
      "conceal each effect in recordings made by demcal, calibrate without it, diagnose: "
      "confusion matrix and recovery table");
  stc->add_option("--params", st.params, "true micro-parameters (default: Table 5)");
  stc->add_option("--concealed", st.effects, "effects to conceal, comma-separated (default: all)");
  stc->add_option("--sigma3", st.sigma3, "confining pressures of the recordings [kPa]")
      ->capture_default_str();
  stc->add_option("--layers", st.layers, "layer counts of the recordings")->capture_default_str();
  stc->add_option("--strength", st.o.strength, "concealed value = strength x the typical value")
      ->capture_default_str();
  stc->add_option("--noise", st.o.noise_kpa, "s.d. of the recordings' noise [kPa]")
      ->capture_default_str();
  stc->add_flag("--volumetric", st.o.volumetric,
                "the recordings also carry the volumetric strain (drained volume change), "
                "which the diagnosis then compares as well");
  stc->add_option("--noise-volumetric", st.o.noise_volumetric,
                  "s.d. of the recordings' volumetric-strain noise [-]")
      ->capture_default_str();
  stc->add_option("--truth-seeds", st.truth_seeds, "packing seeds of the recordings")
      ->capture_default_str();
  stc->add_flag("--common-packings", st.o.common_packings,
                "recordings on the model's own packing seeds (--truth-seeds = --packing-seeds): "
                "no packing noise between them, a probe of what the curves determine, not the "
                "self-test's protocol");
  stc->add_option("--calibration-iterations", st.o.calibration_iterations,
                  "Ceres iterations of the calibration without the effect")
      ->capture_default_str();
  stc->add_flag("--no-null", st.no_null, "skip the case without an effect");
  stc->add_flag("--no-calibrate", st.no_calibrate, "diagnose at the true parameters");
  diag_common(stc, st.o.diagnosis, st.candidates, st.free, st.packing_seeds, st.noise_seeds,
              st.no_plots);
  stc->add_option("--out", st.o.out_dir, "output folder")->capture_default_str();

  bool effects_json = false;
  CLI::App* e = app.add_subcommand("effects", "list the optional physics effects");
  e->add_flag("--json", effects_json, "as JSON");

  LabArgs lab_args;
  std::string lab_out = "results/lab";
  bool no_plots = false;
  CLI::App* al = app.add_subcommand(
      "analyze-lab", "Duncan-Chang and Mohr-Coulomb analysis of triaxial recordings");
  lab_args.Add(al);
  al->add_option("--out", lab_out, "output folder")->capture_default_str();
  al->add_flag("--no-plots", no_plots, "tables only, no PNG/SVG figures");

  std::string seed_out = "objectives/data/seed_lab_curves.csv";
  std::string seed_tensile_out = "objectives/data/seed_geogrid_tensile.csv";
  CLI::App* ms =
      app.add_subcommand("make-seed-data",
                         "rebuild the embedded seed-study curves from its tables (see the rule "
                         "in the file's header)");
  ms->add_option("--out", seed_out, "lab CSV to write")->capture_default_str();
  ms->add_option("--tensile-out", seed_tensile_out, "geogrid target CSV to write")
      ->capture_default_str();

  CLI11_PARSE(app, argc, argv);
  try {
    if (t->parsed()) return CmdTriaxial(tri, tri_out);
    if (b->parsed()) return CmdBench(bench, particles, bench_json, bench_export);
    if (e->parsed()) return CmdEffects(effects_json);
    if (tn->parsed()) return CmdTensile(ten);
    if (mi->parsed()) {
      micro.sphere_diameter = sphere_diameter_mm * 1e-3;
      RunMicroStudy(micro_params.empty() ? ParamsFile{} : ReadParamsFile(micro_params), micro);
      std::printf("micro: results in %s (report.md, figures, case folders with VTK)\n",
                  micro.out_dir.c_str());
      return 0;
    }
    if (ca->parsed()) return CmdCalibrate(cal);
    if (sy->parsed()) return CmdSyntheticLab(syn);
    if (dgc->parsed()) return CmdDiagnose(dg);
    if (stc->parsed()) return CmdSelftest(st);
    if (cp->parsed()) {
      camp.report = !camp_no_report;
      return CmdCampaign(campaign_file, camp);
    }
    if (al->parsed()) return CmdAnalyzeLab(lab_args, lab_out, !no_plots);
    if (ms->parsed()) return CmdMakeSeedData(seed_out, seed_tensile_out);
  } catch (const std::exception& ex) {
    std::fprintf(stderr, "demcal: error: %s\n", ex.what());
    return 2;
  }
  return 0;
}
