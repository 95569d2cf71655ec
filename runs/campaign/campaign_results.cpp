// Campaign results: the table (CSV and HDF5), sensitivity indices, charts and
// a Markdown report, all rebuilt from the journal.
#include <fmt/format.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <map>
#include <stdexcept>

#include "runs/campaign/campaign_journal.h"
#include "runs/campaign/campaign_runner.h"
#include "runs/campaign/sensitivity.h"
#include "runs/files/gnuplot_figure.h"
#include "runs/files/h5_file.h"
#include "runs/files/output_file.h"

namespace demcal {

namespace {
// Output `k` per design row, averaged over the seeds; NaN when a run failed.
std::vector<double> RowMeans(const CampaignSpec& spec, const std::map<size_t, JournalRow>& rows,
                             size_t k, size_t design_rows) {
  std::vector<double> y(design_rows, 0.0);
  const size_t ns = spec.seeds.size();
  for (size_t r = 0; r < design_rows; ++r) {
    for (size_t s = 0; s < ns; ++s) {
      const auto it = rows.find(r * ns + s);
      const double v =
          it == rows.end() || !it->second.outcome.ok ? NAN : it->second.outcome.outputs[k];
      y[r] += v / ns;
    }
  }
  return y;
}

void BarChart(const std::string& dir, const std::string& name, const std::string& title,
              const std::vector<std::string>& labels, const std::vector<std::vector<double>>& bars,
              const std::vector<std::string>& bar_names,
              const std::vector<std::vector<std::pair<double, double>>>& ci) {
  PlotFigure f;
  f.title = title;
  f.xlabel = "";
  for (size_t j = 0; j < labels.size(); ++j) f.xtics.push_back({j + 1.0, labels[j]});
  f.ylabel = "index";
  f.key = "top right";
  f.xmin = 0.4;
  f.xmax = labels.size() + 0.6;
  const char* colors[] = {"#1f77b4", "#d62728", "#2ca02c"};
  for (size_t b = 0; b < bars.size(); ++b) {
    PlotSeries s{bar_names[b], {}, {}, "impulses", colors[b % 3]};
    for (size_t j = 0; j < labels.size(); ++j) {
      s.x.push_back(j + 1 + 0.15 * (b - 0.5 * (bars.size() - 1)));
      s.y.push_back(bars[b][j]);
    }
    f.series.push_back(s);
    PlotSeries pts{"", s.x, s.y, "points", colors[b % 3]};
    f.series.push_back(pts);
    if (b < ci.size() && !ci[b].empty())
      for (size_t j = 0; j < labels.size(); ++j)
        f.series.push_back(
            {"", {s.x[j], s.x[j]}, {ci[b][j].first, ci[b][j].second}, "lines", "#000000"});
  }
  RenderFigure(f, dir, name);
}
}  // namespace

void WriteCampaignResults(const CampaignSpec& spec, const std::string& dir, bool report) {
  CampaignJournal journal(dir + "/journal.csv", spec, true);
  const auto& rows = journal.rows();
  const std::vector<RunInput> runs = ExpandCampaign(spec);
  // Table: index order, no wall time (identical however the campaign ran).
  std::FILE* f = OpenForWriting(dir + "/results.csv");
  std::fprintf(f, "%s\n", CampaignJournal::Header(spec, false).c_str());
  for (const auto& [i, row] : rows)
    std::fprintf(f, "%s\n", CampaignJournal::FormatRow(row.input, row.outcome, false).c_str());
  std::fclose(f);
  f = OpenForWriting(dir + "/timings.csv");
  std::fprintf(f, "index,wall_time_s\n");
  for (const auto& [i, row] : rows) std::fprintf(f, "%zu,%.6g\n", i, row.outcome.wall_time_s);
  std::fclose(f);
  {
    H5File h(dir + "/results.h5", H5File::kCreate);
    std::vector<uint64_t> index, seed;
    std::vector<uint8_t> ok;
    std::vector<double> wall;
    for (const auto& [i, row] : rows) {
      index.push_back(i);
      seed.push_back(row.input.seed);
      ok.push_back(row.outcome.ok);
      wall.push_back(row.outcome.wall_time_s);
    }
    h.Write("/index", index);
    h.Write("/seed", seed);
    h.Write("/ok", ok);
    h.Write("/wall_time_s", wall);
    for (size_t j = 0; j < spec.parameters.size(); ++j) {
      std::vector<double> v;
      for (const auto& [i, row] : rows) v.push_back(row.input.values[j]);
      h.Write("/parameters/" + spec.parameters[j].name, v);
    }
    for (size_t k = 0; k < spec.outputs.size(); ++k) {
      std::vector<double> v;
      for (const auto& [i, row] : rows) v.push_back(row.outcome.outputs[k]);
      h.Write("/outputs/" + spec.outputs[k], v);
    }
    h.Attribute("/", "campaign_toml", spec.text);
  }
  if (!report) return;

  std::ofstream md(dir + "/report.md");
  size_t failed = 0;
  for (const auto& [i, row] : rows) failed += !row.outcome.ok;
  md << "# Campaign " << spec.name << "\n\n"
     << rows.size() << " of " << runs.size() << " runs finished, " << failed << " failed; "
     << spec.method << " design over " << spec.parameters.size() << " parameters, "
     << spec.seeds.size() << " packing seed(s).\n\n"
     << "Tables: `results.csv` (one row per run), `results.h5`, `timings.csv`.\n\n";
  std::vector<std::string> labels;
  for (const auto& p : spec.parameters) labels.push_back(p.name);
  const UnitDesign design = spec.Design();
  const bool complete = rows.size() == runs.size();

  for (size_t k = 0; k < spec.outputs.size() && complete; ++k) {
    const std::string& out = spec.outputs[k];
    const std::vector<double> y = RowMeans(spec, rows, k, design.size());
    bool finite = true;
    for (double v : y) finite = finite && std::isfinite(v);
    if (!finite && spec.method != "morris") {
      md << "Sensitivity of `" << out << "` not computed: some runs failed.\n\n";
      continue;
    }
    if (spec.method == "morris") {
      const MorrisDesign m = MakeMorrisDesign(static_cast<int>(labels.size()), spec.trajectories,
                                              spec.design_seed, spec.levels);
      const auto idx = AnalyseMorris(m, y);
      f = OpenForWriting(dir + "/morris_" + out + ".csv");
      std::fprintf(f, "parameter,mu,mu_star,mu_star_low,mu_star_high,sigma,effects\n");
      md << "## Morris elementary effects of `" << out
         << "`\n\n| parameter | mu* [95% CI] | sigma | mu | effects |\n|---|---|---|---|---|\n";
      std::vector<double> mus, sig;
      std::vector<std::pair<double, double>> ci;
      for (size_t j = 0; j < idx.size(); ++j) {
        std::fprintf(f, "%s,%.6g,%.6g,%.6g,%.6g,%.6g,%d\n", labels[j].c_str(), idx[j].mu,
                     idx[j].mu_star, idx[j].mu_star_low, idx[j].mu_star_high, idx[j].sigma,
                     idx[j].effects);
        ci.push_back({idx[j].mu_star_low, idx[j].mu_star_high});
        md << "| " << labels[j] << " | "
           << fmt::format("{:.4g} [{:.4g}, {:.4g}]", idx[j].mu_star, idx[j].mu_star_low,
                          idx[j].mu_star_high)
           << " | " << fmt::format("{:.4g}", idx[j].sigma) << " | "
           << fmt::format("{:.4g}", idx[j].mu) << " | " << idx[j].effects << " |\n";
        mus.push_back(idx[j].mu_star);
        sig.push_back(idx[j].sigma);
      }
      std::fclose(f);
      md << "\n(effects per unit of each parameter's range; ![](morris_" << out << ".png))\n\n";
      BarChart(dir, "morris_" + out, "Morris sensitivity of " + out, labels, {mus, sig},
               {"mu* (95% bootstrap CI)", "sigma"}, {ci});
    } else if (spec.method == "saltelli") {
      const SaltelliDesign sd = MakeSaltelliDesign(static_cast<int>(labels.size()), spec.base);
      const auto idx = AnalyseSobol(sd, y, 200);
      f = OpenForWriting(dir + "/sobol_" + out + ".csv");
      std::fprintf(f, "parameter,first,first_low,first_high,total,total_low,total_high\n");
      md << "## Sobol' indices of `" << out
         << "` (95% bootstrap CI)\n\n| parameter | first | total |\n|---|---|---|\n";
      std::vector<double> s1, st;
      std::vector<std::pair<double, double>> c1, ct;
      for (size_t j = 0; j < idx.size(); ++j) {
        const auto& i = idx[j];
        std::fprintf(f, "%s,%.6g,%.6g,%.6g,%.6g,%.6g,%.6g\n", labels[j].c_str(), i.first,
                     i.first_low, i.first_high, i.total, i.total_low, i.total_high);
        md << "| " << labels[j] << " | "
           << fmt::format("{:.3f} [{:.3f}, {:.3f}]", i.first, i.first_low, i.first_high) << " | "
           << fmt::format("{:.3f} [{:.3f}, {:.3f}]", i.total, i.total_low, i.total_high) << " |\n";
        s1.push_back(i.first);
        st.push_back(i.total);
        c1.push_back({i.first_low, i.first_high});
        ct.push_back({i.total_low, i.total_high});
      }
      std::fclose(f);
      md << "\n![](sobol_" << out << ".png)\n\n";
      BarChart(dir, "sobol_" + out, "Sobol' indices of " + out, labels, {s1, st},
               {"first order", "total"}, {c1, ct});
    }
  }
  // Output against each parameter, and the design's coverage.
  md << "## Outputs against parameters\n\n";
  for (size_t k = 0; k < spec.outputs.size(); ++k)
    for (size_t j = 0; j < spec.parameters.size() && j < 8; ++j) {
      PlotSeries s{"runs", {}, {}, "points", "#1f77b4"};
      for (const auto& [i, row] : rows)
        if (row.outcome.ok) {
          s.x.push_back(row.input.values[j]);
          s.y.push_back(row.outcome.outputs[k]);
        }
      if (s.x.empty()) continue;  // every run failed
      const std::string name = fmt::format("scatter_{}_{}", spec.outputs[k], j + 1);
      RenderFigure({spec.outputs[k] + " against " + labels[j], labels[j], spec.outputs[k], {s}},
                   dir, name);
      md << "![](" << name << ".png)\n";
    }
  if (spec.parameters.size() >= 2) {
    PlotSeries s{"design points", {}, {}, "points", "#2ca02c"};
    for (const auto& row : design) {
      s.x.push_back(row[0]);
      s.y.push_back(row[1]);
    }
    PlotFigure cov{"Design coverage (unit coordinates)", labels[0], labels[1], {s}};
    cov.xmin = cov.ymin = 0;
    cov.xmax = cov.ymax = 1;
    cov.equal_axes = true;
    RenderFigure(cov, dir, "design_coverage");
    md << "\n## Design coverage\n\n![](design_coverage.png)\n";
  }
}

}  // namespace demcal
