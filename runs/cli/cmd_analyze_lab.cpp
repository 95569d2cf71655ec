// `demcal analyze-lab`: Duncan-Chang and Mohr-Coulomb analysis of recordings.
#include <CLI/CLI.hpp>
#include <cmath>
#include <cstdio>
#include <memory>
#include <nlohmann/json.hpp>

#include "runs/cli/cli_args.h"
#include "runs/cli/subcommand.h"
#include "runs/jobs/lab_analysis.h"

namespace demcal {

namespace {

int CmdAnalyzeLab(const LabArgs& lab_args, const std::string& out, bool plots) {
  const LabData lab = LoadLab(lab_args.Files(), false);
  const nlohmann::json j = AnalyzeLab(lab, out, plots);
  // NaN is null in JSON: a figure the data do not give.
  auto num = [](const nlohmann::json& v) { return v.is_number() ? v.get<double>() : NAN; };
  std::printf("analyze-lab: %zu tests from %s\n", lab.tests.size(), lab.source.c_str());
  std::printf("%-7s %9s %9s %7s %7s %7s %9s %9s\n", "layers", "a", "b", "R_f", "K", "n", "c_kPa",
              "phi_deg");
  for (const auto& m : j.value("mohr_coulomb", nlohmann::json::array())) {
    const int layers = m["layers"].get<int>();
    nlohmann::json d = {
        {"a", nullptr}, {"b", nullptr}, {"R_f", nullptr}, {"K", nullptr}, {"n", nullptr}};
    for (const auto& x : j.value("duncan_chang", nlohmann::json::array()))
      if (x["layers"].get<int>() == layers) d = x;
    std::printf("%-7d %9.5f %9.5f %7.3f %7.3f %7.3f %9.2f %9.2f\n", layers, num(d["a"]),
                num(d["b"]), num(d["R_f"]), num(d["K"]), num(d["n"]), num(m["c_kPa"]),
                num(m["phi_deg"]));
  }
  for (const auto& w : j["skipped"])
    std::printf("not computed: %s\n", w.get<std::string>().c_str());
  std::printf(
      "results: %s/duncan_chang.csv, mohr_coulomb.csv, reinforcement_R.csv, "
      "equivalent_confinement.csv, summary.json%s\n",
      out.c_str(), plots ? ", *.png, *.svg" : "");
  return 0;
}

}  // namespace

namespace {
struct AnalyzeLabCommand {
  LabArgs lab_args;
  std::string lab_out = "results/lab";
  bool no_plots = false;
};
}  // namespace

Subcommand AddAnalyzeLabCommand(CLI::App& app) {
  auto s = std::make_shared<AnalyzeLabCommand>();
  CLI::App* al = app.add_subcommand(
      "analyze-lab", "Duncan-Chang and Mohr-Coulomb analysis of triaxial recordings");
  s->lab_args.Add(al);
  al->add_option("--out", s->lab_out, "output folder")->capture_default_str();
  al->add_flag("--no-plots", s->no_plots, "tables only, no PNG/SVG figures");

  return {al, [s] { return CmdAnalyzeLab(s->lab_args, s->lab_out, !s->no_plots); }};
}

}  // namespace demcal
