// `demcal diagnose-selftest`: conceal each effect in demcal's own recordings and diagnose them.
#include <CLI/CLI.hpp>
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include "runs/cli/diagnosis_args.h"
#include "runs/cli/subcommand.h"
#include "runs/files/params_file.h"
#include "runs/jobs/diagnosis_selftest.h"

namespace demcal {

namespace {

struct SelftestArgs {
  std::string params, effects, sigma3 = "50,200", layers = "0,2", candidates, free,
                               packing_seeds = "1", noise_seeds = "2,3,4,5", truth_seeds = "101";
  bool no_null = false, no_calibrate = false, no_plots = false;
  std::vector<std::string> reuse_runs;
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
  a.o.diagnosis.reuse_journals = a.reuse_runs;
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

}  // namespace

namespace {
struct SelftestCommand {
  SelftestArgs st;  // its diagnosis defaults (scale 4, 10 refit iterations): SelftestOptions
};
}  // namespace

Subcommand AddDiagnoseSelftestCommand(CLI::App& app) {
  auto s = std::make_shared<SelftestCommand>();
  CLI::App* stc = app.add_subcommand(
      "diagnose-selftest",
      "conceal each effect in recordings made by demcal, calibrate without it, diagnose: "
      "confusion matrix and recovery table");
  stc->add_option("--params", s->st.params, "true micro-parameters (default: Table 5)");
  stc->add_option("--concealed", s->st.effects,
                  "effects to conceal, comma-separated (default: all)");
  stc->add_option("--sigma3", s->st.sigma3, "confining pressures of the recordings [kPa]")
      ->capture_default_str();
  stc->add_option("--layers", s->st.layers, "layer counts of the recordings")
      ->capture_default_str();
  stc->add_option("--strength", s->st.o.strength, "concealed value = strength x the typical value")
      ->capture_default_str();
  stc->add_option("--noise", s->st.o.noise_kpa, "s.d. of the recordings' noise [kPa]")
      ->capture_default_str();
  stc->add_flag("--volumetric", s->st.o.volumetric,
                "the recordings also carry the volumetric strain (drained volume change), "
                "which the diagnosis then compares as well");
  stc->add_option("--noise-volumetric", s->st.o.noise_volumetric,
                  "s.d. of the recordings' volumetric-strain noise [-]")
      ->capture_default_str();
  stc->add_option("--truth-seeds", s->st.truth_seeds, "packing seeds of the recordings")
      ->capture_default_str();
  stc->add_flag("--common-packings", s->st.o.common_packings,
                "recordings on the model's own packing seeds (--truth-seeds = --packing-seeds): "
                "no packing noise between them, a probe of what the curves determine, not the "
                "self-test's protocol");
  stc->add_option("--calibration-iterations", s->st.o.calibration_iterations,
                  "Ceres iterations of the calibration without the effect")
      ->capture_default_str();
  stc->add_flag("--no-null", s->st.no_null, "skip the case without an effect");
  stc->add_flag("!--no-follow-next-test", s->st.o.follow_next_test,
                "when a case's diagnosis advises a further test, do not record it and diagnose "
                "again with it");
  stc->add_flag("--no-calibrate", s->st.no_calibrate, "diagnose at the true parameters");
  AddDiagnosisOptions(stc, s->st.o.diagnosis, s->st.candidates, s->st.free, s->st.packing_seeds,
                      s->st.noise_seeds, s->st.no_plots);
  stc->add_option("--reuse-runs", s->st.reuse_runs,
                  "run journals (journal.csv) whose finished runs serve each case's diagnosis "
                  "where they are its runs (repeatable; e.g. a diagnosis of the same protocol "
                  "at the same point: its base and noise-packing runs)")
      ->check(CLI::ExistingFile);
  stc->add_option("--out", s->st.o.out_dir, "output folder")->capture_default_str();

  return {stc, [s] { return CmdSelftest(s->st); }};
}

}  // namespace demcal
