// The diagnosis options of `diagnose` and `diagnose-selftest`.
#pragma once
#include <CLI/CLI.hpp>
#include <string>
#include <vector>

#include "runs/cli/cli_args.h"
#include "runs/jobs/diagnosis_job.h"

namespace demcal {

struct DiagnoseArgs {
  LabArgs lab;
  std::string params, effects, free, packing_seeds = "1", noise_seeds = "2,3,4,5";
  bool no_plots = false;
  std::vector<std::string> reuse_runs;
  std::string follow;  // a diagnosis.json whose next-test advice these recordings follow
  bool no_reuse_runs = false;
  bool limits_only = false;  // locate and name: no model step, no held pass
  DiagnosisJobOptions o;
};

// The comma lists of `a` into `o`, and the report switch.
void ApplyDiagnoseLists(const DiagnoseArgs& a, DiagnosisJobOptions* o);

// Registers the method's and the runner's options on `c`.
void AddDiagnosisOptions(CLI::App* c, DiagnosisJobOptions& o, std::string& effects,
                         std::string& free, std::string& pseeds, std::string& nseeds,
                         bool& no_plots);

}  // namespace demcal
