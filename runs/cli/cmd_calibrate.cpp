// `demcal calibrate`: the main job (no options = the embedded seed data).
#include <CLI/CLI.hpp>
#include <memory>
#include <sstream>

#include "objectives/hold_out.h"
#include "objectives/seed_study.h"
#include "runs/cli/cli_args.h"
#include "runs/cli/subcommand.h"
#include "runs/executor/rank_dispatch.h"
#include "runs/files/calibration_file.h"
#include "runs/files/lab_files.h"
#include "runs/files/params_file.h"
#include "runs/files/toml_input.h"
#include "runs/jobs/calibration_job.h"

namespace demcal {

namespace {

struct CalibrateArgs {
  LabArgs lab;
  std::string tensile, config, params, stages;
  std::string hold_out;        // comma-separated HoldOutSelector entries
  double scale = 0;            // 0 = the configuration's
  double target_scale = 0;     // 0 = the configuration's
  int target_evaluations = 0;  // 0 = the configuration's
  CalibrationRunOptions run;
  bool no_plots = false;
};

int CmdCalibrate(CalibrateArgs a) {
  SayHowToResumeWhenStopped();
  CalibrationConfig config =
      a.config.empty()
          ? DefaultCalibrationConfig()
          : ParseCalibrationToml(ReadTextFile(a.config, "calibration config"), a.config);
  if (a.scale > 0) config.scale = a.scale;
  if (a.target_scale > 0) config.target_scale = a.target_scale;
  if (a.target_evaluations != 0)
    for (auto& [name, st] : config.stage)
      if (st.kind == StageKind::kBridge) st.bridge.max_target_evaluations = a.target_evaluations;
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
  LabData lab = LoadLab(files, a.run.quiet);
  const TensileTarget target = LoadTensileTarget(a.tensile);
  a.run.data_identity =
      LabDataIdentity(files) + "\n" +
      (a.tensile.empty() ? SeedTensileCsv() : ReadTextFile(a.tensile, "tensile target file"));
  if (!a.hold_out.empty()) {  // cross-validation: fit the rest
    const std::vector<std::string> sel = NameList(a.hold_out);
    const HeldOut held = ResolveHoldOut(lab, sel);
    const std::string what = DescribeHeldOut(lab, held);
    lab = WithoutHeldOut(lab, held);
    lab.warnings.push_back("held out of the calibration (--hold-out " + a.hold_out + "): " + what +
                           "; diagnose with the same --hold-out");
    a.run.data_identity += "\nhold-out: " + a.hold_out;
  }
  a.run.report = !a.no_plots;
  const CalibrationSummary s = RunCalibration(config, lab, target, a.run);
  if (RankIndex() != 0) return 0;  // under mpirun rank 0 reports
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

}  // namespace

namespace {
struct CalibrateCommand {
  CalibrateArgs cal;
};
}  // namespace

Subcommand AddCalibrateCommand(CLI::App& app) {
  auto s = std::make_shared<CalibrateCommand>();
  CLI::App* ca = app.add_subcommand(
      "calibrate",
      "calibrate the micro-parameters to the lab curves and the geogrid target (the main job; "
      "no options = the embedded seed data)");
  s->cal.lab.Add(ca);
  ca->add_option("--tensile", s->cal.tensile, "geogrid target CSV (default: PET50-50, 50 kN/m)");
  ca->add_option("--config", s->cal.config, "calibration TOML (stages, bounds, optimisers)");
  ca->add_option("--params", s->cal.params, "start values: a TOML micro-parameter file");
  ca->add_option(
      "--stages", s->cal.stages,
      "comma-separated stages to run (geogrid,clay,cohesion,interface,validation,fullscale,"
      "bridge or one the config defines); default: the configuration's");
  ca->add_option("--hold-out", s->cal.hold_out,
                 "cross-validation: recordings not fitted, comma-separated: sigma3=KPA, "
                 "layers=N, volumetric (then demcal diagnose --hold-out the same)");
  ca->add_option("--scale", s->cal.scale,
                 "particle-size scale of the calibration runs (default 3)");
  ca->add_option("--target-scale", s->cal.target_scale,
                 "scale the bridge stage carries the parameters to (default 1, the study's "
                 "specimen; finer than --scale)");
  ca->add_option("--target-evaluations", s->cal.target_evaluations,
                 "the bridge's budget of target-scale evaluations (default 5; with --resume a "
                 "larger one continues a bridge that spent its budget, keeping every run)");
  ca->add_flag("--resume", s->cal.run.resume, "continue the journal in --out");
  ca->add_flag("--retry-failed", s->cal.run.retry_failed,
               "with --resume: run again the runs the journal records as failed (they are "
               "replayed as failed otherwise)");
  ca->add_option("--workers", s->cal.run.workers, "runs at once; 0 = all cores")
      ->capture_default_str();
  ca->add_option("--cache", s->cal.run.cache_dir, "folder of cached packings");
  ca->add_option("--reuse-runs", s->cal.run.reuse_journals,
                 "run journals (journal.csv) of other calibrations whose finished runs are "
                 "served instead of rerun where they are this calibration's (repeatable)")
      ->check(CLI::ExistingFile);
  ca->add_option("--out", s->cal.run.out_dir, "output folder")->capture_default_str();
  ca->add_flag("--quiet", s->cal.run.quiet, "no progress on stderr");
  ca->add_flag("--no-plots", s->cal.no_plots, "tables only, no figures or report");

  return {ca, [s] { return CmdCalibrate(s->cal); }};
}

}  // namespace demcal
