// `demcal campaign`: a design of experiments or sensitivity campaign (local cores or MPI).
#include <CLI/CLI.hpp>
#include <cstdio>
#include <memory>

#include "runs/campaign/campaign_runner.h"
#include "runs/cli/subcommand.h"
#include "runs/executor/rank_dispatch.h"
#include "runs/files/lab_files.h"
#include "runs/files/toml_input.h"

namespace demcal {

namespace {

int CmdCampaign(const std::string& file, CampaignOptions o) {
  SayHowToResumeWhenStopped();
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

}  // namespace

namespace {
struct CampaignCommand {
  std::string campaign_file;
  CampaignOptions camp;
  bool camp_no_report = false;
};
}  // namespace

Subcommand AddCampaignCommand(CLI::App& app) {
  auto s = std::make_shared<CampaignCommand>();
  CLI::App* cp = app.add_subcommand(
      "campaign",
      "run a design of experiments / sensitivity campaign (all local cores, or MPI "
      "ranks under mpirun)");
  cp->add_option("FILE", s->campaign_file, "campaign TOML file")->required();
  cp->add_option("--out", s->camp.out_dir, "output folder (journal, tables, report)")
      ->capture_default_str();
  cp->add_flag("--resume", s->camp.resume, "continue the journal in --out");
  cp->add_option("--workers", s->camp.workers, "local runs at once; 0 = cores / threads per run")
      ->capture_default_str();
  cp->add_option("--cache", s->camp.cache_dir, "folder of cached packings");
  cp->add_flag("--quiet", s->camp.quiet, "no progress on stderr");
  cp->add_flag("--no-report", s->camp_no_report, "journal and tables only");

  return {cp, [s] {
            s->camp.report = !s->camp_no_report;
            return CmdCampaign(s->campaign_file, s->camp);
          }};
}

}  // namespace demcal
