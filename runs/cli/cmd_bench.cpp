// `demcal bench`: times the shear phase of a consolidated, bonded specimen.
#include <CLI/CLI.hpp>
#include <cmath>
#include <cstdio>
#include <memory>
#include <nlohmann/json.hpp>
#include <stdexcept>

#include "runs/cli/specimen_args.h"
#include "runs/cli/subcommand.h"

namespace demcal {

namespace {

int CmdBench(SpecimenArgs a, double particles, bool json, const std::string& export_path) {
  // Pick the scale that gives about the requested number of particles.
  if (particles > 0) {
    SpecimenGeometry g;
    a.scale = std::cbrt(g.ExpectedParticles(0.45) / particles);
  }
  a.snapshots.clear();
  if (!export_path.empty()) a.snapshots = {0.0};
  a.quiet = a.quiet || json;
  const ModelParameters params = a.Params();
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

}  // namespace

namespace {
struct BenchCommand {
  SpecimenArgs bench;
  double particles = 0;
  bool bench_json = false;
  std::string bench_export;
};
}  // namespace

Subcommand AddBenchCommand(CLI::App& app) {
  auto s = std::make_shared<BenchCommand>();
  s->bench.strain = 0.02;
  CLI::App* b = app.add_subcommand(
      "bench", "time the shear phase of a consolidated, bonded specimen (particle-steps/s)");
  s->bench.Add(b, false);
  b->add_option("--particles", s->particles,
                "approximate particle count (overrides --scale); 0 = use --scale")
      ->capture_default_str();
  b->add_flag("--json", s->bench_json, "print one JSON object");
  b->add_option("--export-packing", s->bench_export,
                "write the consolidated specimen (x y z r per line, SI) for peer codes");

  return {b, [s] { return CmdBench(s->bench, s->particles, s->bench_json, s->bench_export); }};
}

}  // namespace demcal
