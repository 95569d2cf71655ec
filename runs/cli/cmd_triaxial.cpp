// `demcal triaxial`: one consolidated triaxial test, with its curve, summary, run.h5 and figures.
#include <fmt/format.h>

#include <CLI/CLI.hpp>
#include <filesystem>
#include <fstream>
#include <memory>
#include <nlohmann/json.hpp>

#include "runs/cli/specimen_args.h"
#include "runs/cli/subcommand.h"
#include "runs/files/params_file.h"
#include "runs/files/triaxial_output.h"

namespace demcal {

namespace {

int CmdTriaxial(const SpecimenArgs& a, const std::string& out) {
  const ModelParameters params = a.Params();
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

}  // namespace

namespace {
struct TriaxialCommand {
  SpecimenArgs tri;
  std::string tri_out = "results/triaxial";
};
}  // namespace

Subcommand AddTriaxialCommand(CLI::App& app) {
  auto s = std::make_shared<TriaxialCommand>();
  CLI::App* t = app.add_subcommand("triaxial", "run one consolidated triaxial test");
  s->tri.Add(t, true);
  t->add_option("--out", s->tri_out, "output folder")->capture_default_str();

  return {t, [s] { return CmdTriaxial(s->tri, s->tri_out); }};
}

}  // namespace demcal
