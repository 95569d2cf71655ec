// `demcal diagnose`: locate, name and model the physics the calibration left out.
#include <toml++/toml.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <memory>

#include "calibrate/diagnosis/next_test.h"
#include "runs/cli/diagnosis_args.h"
#include "runs/cli/subcommand.h"
#include "runs/executor/rank_dispatch.h"
#include "runs/files/diagnosis_report.h"
#include "runs/files/params_file.h"
#include "runs/files/toml_input.h"

namespace demcal {

namespace {

int CmdDiagnose(DiagnoseArgs a) {
  SayHowToResumeWhenStopped();
  if (a.params.empty())
    throw std::invalid_argument(
        "diagnose needs --params: the calibrated micro-parameters (calibrated.toml from "
        "demcal calibrate)");
  ApplyDiagnoseLists(a, &a.o);
  if (a.limits_only) {
    a.o.max_effects = 0;
    a.o.hold_implausible = false;
  }
  const LabFiles files = a.lab.Files();
  const LabData lab = LoadLab(files, a.o.quiet);
  const std::string params_text = ReadTextFile(a.params, "params file");
  const ModelParameters params = ParseParamsToml(params_text, a.params);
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
  // Following an earlier diagnosis' advice: the advised test must be in
  // these recordings, and the pair it could not separate is what is tested.
  if (!a.follow.empty()) {
    const NextTestAdvice adv = ReadNextTestAdvice(a.follow);
    const NextTestRow& best = adv.rows.front();
    if (const std::string miss = MissingForAdvisedTest(lab, best.test); !miss.empty())
      throw std::invalid_argument("diagnose --follow " + a.follow + ": " + miss);
    static_cast<DiagnosisOptions&>(a.o) = FollowAdviceOptions(a.o, adv.a, adv.b);
    if (!a.o.quiet)
      std::fprintf(stderr,
                   "diagnose: following %s: %s, then refitting %s and %s (BIC gap there %.3g)\n",
                   a.follow.c_str(), best.test.words.c_str(), adv.a.c_str(),
                   adv.b.empty() ? "no effect" : adv.b.c_str(), adv.bic_b - adv.bic_a);
  }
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
  if (RankIndex() != 0) return 0;  // under mpirun rank 0 reports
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
  if (!a.follow.empty()) {
    const NextTestAdvice adv = ReadNextTestAdvice(a.follow);
    std::string why;
    const double gap = PairBicGap(s, adv.a, adv.b, &why);
    const std::string b = adv.b.empty() ? "no effect" : adv.b;
    if (std::isnan(gap))
      std::printf("followed: %s\n", why.c_str());
    else
      std::printf(
          "followed: BIC of %s - BIC of %s = %.3g with the advised test (%.3g before): %s\n",
          b.c_str(), adv.a.c_str(), gap, adv.bic_b - adv.bic_a,
          std::fabs(gap) >= 6 ? "separated (|gap| >= 6)" : "still not separated");
  }
  std::printf("results: %s/diagnosis.json, report.md, params_after.toml\n", a.o.out_dir.c_str());
  return 0;
}

}  // namespace

namespace {
struct DiagnoseCommand {
  DiagnoseArgs dg;
};
}  // namespace

Subcommand AddDiagnoseCommand(CLI::App& app) {
  auto s = std::make_shared<DiagnoseCommand>();
  CLI::App* dgc = app.add_subcommand(
      "diagnose",
      "locate where simulation and recordings differ, name the physics left out, add it, "
      "refit and show the fit improve");
  s->dg.lab.Add(dgc);
  dgc->add_option("--params", s->dg.params, "calibrated micro-parameters (calibrated.toml)");
  AddDiagnosisOptions(dgc, s->dg.o, s->dg.effects, s->dg.free, s->dg.packing_seeds,
                      s->dg.noise_seeds, s->dg.no_plots);
  dgc->add_option("--follow", s->dg.follow,
                  "the diagnosis.json whose next-test advice these recordings follow: they must "
                  "hold the advised test; the pair it could not separate is refitted on them");
  dgc->add_option("--reuse-runs", s->dg.reuse_runs,
                  "run journals (journal.csv) whose finished runs are served instead of rerun "
                  "(repeatable; default: the journal beside --params, if there is one)");
  dgc->add_flag("--no-reuse-runs", s->dg.no_reuse_runs,
                "make every run here, even with a journal beside --params");
  dgc->add_option("--out", s->dg.o.out_dir, "output folder")->capture_default_str();
  // What could these recordings show? The score tests and detection limits
  // need only the base, noise and fingerprint runs; the model step is most
  // of a diagnosis' cost.
  dgc->add_flag("--limits-only", s->dg.limits_only,
                "locate and name only: each candidate's score test and detection limit (the "
                "smallest strength these recordings would detect), no refit and no held pass; "
                "--reveal-candidates 0 skips the further tests' runs too")
      ->excludes("--max-effects")
      ->excludes("--no-hold");

  return {dgc, [s] { return CmdDiagnose(s->dg); }};
}

}  // namespace demcal
