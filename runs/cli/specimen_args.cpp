#include "specimen_args.h"

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <stdexcept>
#include <thread>

#include "runs/cli/progress.h"
#include "runs/executor/triaxial_setup.h"
#include "runs/files/effect_spec.h"
#include "runs/files/params_file.h"

namespace demcal {

void SpecimenArgs::Add(CLI::App* app, bool full) {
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
    app->add_flag("--energy", energy,
                  "book the loading stage's energy balance (work, stored, each dissipation) "
                  "into summary.json; 5-10% slower");
  if (full)
    app->add_option("--snapshot-strains", snapshots,
                    "axial strains at which particles and contacts are stored in run.h5")
        ->capture_default_str();
  app->add_flag("--quiet", quiet, "no progress on stderr");
}

ModelParameters SpecimenArgs::Params() const {
  return params.empty() ? ModelParameters{} : ReadParamsFile(params);
}

int SpecimenArgs::Threads() const {
  return threads > 0 ? threads : std::max(1u, std::thread::hardware_concurrency());
}

PackingOptions SpecimenArgs::Packing(const MicroParameters& clay) const {
  PackingOptions o = PackingOptionsFor(clay, scale, seed, Threads());
  o.geometry.diameter = diameter_mm * 1e-3;
  o.geometry.height = height_mm * 1e-3;
  o.geometry.radius_min = rmin_mm * 1e-3;
  o.geometry.radius_max = rmax_mm * 1e-3;
  o.seating_stress = seating_kpa * 1e3;
  return o;
}

TriaxialOptions SpecimenArgs::Triaxial(const MicroParameters& clay) const {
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
  o.system.track_energy = energy;
  o.system.timestep = timestep;
  o.system.timestep_safety = safety;
  o.max_particle_steps = max_particle_steps;
  return o;
}

PhysicsModel SpecimenArgs::Model(const ModelParameters& p) const {
  PhysicsModel m = ReinforcedModel(p.clay, p.geogrid, p.grid_soil_friction);
  std::vector<EffectRequest> req = p.effects;
  for (const auto& e : effects) req.push_back(ParseEffectSpec(e));
  ApplyEffects(req, m);
  return m;
}

TriaxialResult RunSpecimen(const SpecimenArgs& a, const ModelParameters& params, double* pack_time,
                           bool* cached, int record_points) {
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

}  // namespace demcal
