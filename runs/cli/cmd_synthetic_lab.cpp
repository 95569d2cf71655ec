// `demcal synthetic-lab`: recordings made by demcal itself (known answers).
#include <CLI/CLI.hpp>
#include <filesystem>
#include <fstream>
#include <memory>

#include "runs/cli/cli_args.h"
#include "runs/cli/subcommand.h"
#include "runs/files/effect_spec.h"
#include "runs/files/params_file.h"
#include "runs/jobs/synthetic_lab.h"

namespace demcal {

namespace {

struct SyntheticArgs {
  std::string params, out = "results/synthetic/lab.csv", tensile_out, sigma3 = "50,100,200",
                      layers = "0,1,2,3", seeds = "101";
  std::vector<std::string> effects;
  SyntheticLabOptions o;
};

int CmdSyntheticLab(SyntheticArgs a) {
  const ModelParameters truth = a.params.empty() ? ModelParameters{} : ReadParamsFile(a.params);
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

}  // namespace

namespace {
struct SyntheticLabCommand {
  SyntheticArgs syn;
};
}  // namespace

Subcommand AddSyntheticLabCommand(CLI::App& app) {
  auto s = std::make_shared<SyntheticLabCommand>();
  CLI::App* sy = app.add_subcommand(
      "synthetic-lab",
      "make recordings with demcal itself (known answers for calibration and diagnosis checks)");
  sy->add_option("--params", s->syn.params, "the true micro-parameters (TOML)");
  sy->add_option("--sigma3", s->syn.sigma3, "confining pressures [kPa], comma-separated")
      ->capture_default_str();
  sy->add_option("--layers", s->syn.layers, "layer counts, comma-separated")->capture_default_str();
  sy->add_option("--seeds", s->syn.seeds, "packing seeds averaged per test (not the calibration's)")
      ->capture_default_str();
  sy->add_option("--scale", s->syn.o.scale, "particle-size scale")->capture_default_str();
  sy->add_option("--strain", s->syn.o.strain, "axial strain at the end [-]")->capture_default_str();
  sy->add_option("--points", s->syn.o.points, "recorded points per test")->capture_default_str();
  sy->add_option("--noise", s->syn.o.noise_kpa, "s.d. of Gaussian noise added to q [kPa]")
      ->capture_default_str();
  sy->add_option("--noise-seed", s->syn.o.noise_seed, "seed of the noise")->capture_default_str();
  sy->add_flag("--volumetric", s->syn.o.volumetric,
               "also record the volumetric strain (a drained test's volume change)");
  sy->add_option("--noise-volumetric", s->syn.o.noise_volumetric,
                 "s.d. of Gaussian noise added to the volumetric strain [-]")
      ->capture_default_str();
  sy->add_option("--effect", s->syn.effects, "switch on an effect, NAME:PARAM=VALUE (repeatable)");
  sy->add_option("--cache", s->syn.o.cache_dir, "folder of cached packings");
  sy->add_option("--out", s->syn.out, "lab CSV to write")->capture_default_str();
  sy->add_option("--tensile-out", s->syn.tensile_out, "also write the geogrid tensile target CSV");
  sy->add_flag("--quiet", s->syn.o.quiet, "no progress on stderr");

  return {sy, [s] { return CmdSyntheticLab(s->syn); }};
}

}  // namespace demcal
