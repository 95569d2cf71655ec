// `demcal micro`: the particle-scale analysis of the study's cases.
#include <CLI/CLI.hpp>
#include <cstdio>
#include <memory>

#include "runs/cli/subcommand.h"
#include "runs/files/params_file.h"
#include "runs/jobs/micro_study.h"

namespace demcal {

namespace {
struct MicroCommand {
  MicroOptions micro;
  std::string micro_params;
  double sphere_diameter_mm = 24;
};
}  // namespace

Subcommand AddMicroCommand(CLI::App& app) {
  auto s = std::make_shared<MicroCommand>();
  CLI::App* mi = app.add_subcommand(
      "micro",
      "particle-scale analysis of the study's cases: measuring spheres, force chains, "
      "displacements, VTK");
  mi->add_option("--params", s->micro_params, "TOML micro-parameters (e.g. calibrated.toml)");
  mi->add_option("--scale", s->micro.scale, "particle-size scale (1 = the study's ~26,000)")
      ->capture_default_str();
  mi->add_option("--seed", s->micro.seed, "packing seed")->capture_default_str();
  mi->add_option("--threads", s->micro.threads, "OpenMP threads; 0 = all cores")
      ->capture_default_str();
  mi->add_option("--strain", s->micro.snapshot_strain, "strain of the force-chain snapshot [-]")
      ->capture_default_str();
  mi->add_option("--loading-ramp", s->micro.loading_ramp_strain,
                 "axial strain over which the platens start from rest [-] (the calibration's "
                 "target-scale runs: 0.002; 0 = an abrupt start)")
      ->capture_default_str();
  mi->add_option("--inertial-number", s->micro.inertial_number,
                 "inertial number that sets the loading rate (the calibration's default)")
      ->capture_default_str();
  mi->add_option("--sphere-heights", s->micro.sphere_heights,
                 "measuring-sphere centres as fractions of the specimen height, top first")
      ->capture_default_str();
  mi->add_option("--sphere-diameter", s->sphere_diameter_mm, "measuring-sphere diameter [mm]")
      ->capture_default_str();
  mi->add_option("--out", s->micro.out_dir, "output folder")->capture_default_str();
  mi->add_option("--cache", s->micro.cache_dir, "folder of cached packings");
  mi->add_flag("--quiet", s->micro.quiet, "no progress on stderr");
  mi->add_flag("--resume", s->micro.resume,
               "keep the cases already in --out (same parameters and settings), run the rest");

  return {mi, [s] {
            s->micro.sphere_diameter = s->sphere_diameter_mm * 1e-3;
            const MicroSummary sum = RunMicroStudy(
                s->micro_params.empty() ? ModelParameters{} : ReadParamsFile(s->micro_params),
                s->micro);
            std::printf(
                "micro: %d case(s) run, %d kept from before; results in %s (report.md, figures, "
                "case folders with VTK)\n",
                sum.cases_run, sum.cases_resumed, s->micro.out_dir.c_str());
            return 0;
          }};
}

}  // namespace demcal
