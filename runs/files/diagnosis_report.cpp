#include "diagnosis_report.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <nlohmann/json.hpp>
#include <set>

#include "calibrate/diagnosis/next_test.h"
#include "runs/files/calibration_report.h"
#include "runs/files/gnuplot_figure.h"
#include "runs/files/lab_files.h"
#include "runs/files/output_file.h"
#include "runs/files/params_file.h"

namespace demcal {

namespace {
const char* kLayerColors[] = {"#444444", "#1f77b4", "#2ca02c", "#d62728", "#9467bd", "#8c564b"};

std::string TestName(double s3, int layers) {
  return fmt::format("{:g} kPa, {}", s3,
                     layers == 0 ? std::string("plain")
                                 : fmt::format("{} layer{}", layers, layers > 1 ? "s" : ""));
}

// The other contenders a model step refitted (refit_candidates > 1).
// An interval from the profile (a model step's or one asked for), its
// words and the profile itself.
nlohmann::json IntervalJson(const ProfiledInterval& v, const std::string& words) {
  nlohmann::json profile = nlohmann::json::array();
  for (const auto& p : v.profile) profile.push_back({{"value", p.value}, {"z", p.z}});
  nlohmann::json regions = nlohmann::json::array();
  for (const auto& [lo, hi] : v.regions) regions.push_back({lo, hi});
  const bool ok = v.method == "profile";
  return {{"level", v.level},
          {"lo", ok ? nlohmann::json(v.lo) : nlohmann::json(nullptr)},
          {"hi", ok ? nlohmann::json(v.hi) : nlohmann::json(nullptr)},
          {"open_below", v.open_below},
          {"open_above", v.open_above},
          {"method", v.method},
          {"words", words},
          {"evaluations", v.evaluations},
          {"refitted_points", v.refitted_points},
          {"unsettled_below", v.unsettled_below},
          {"unsettled_above", v.unsettled_above},
          {"settled_lo", v.settled_lo},
          {"settled_hi", v.settled_hi},
          {"searched_hi", v.searched_hi},
          {"between_runs", v.between_runs},
          {"regions", regions},
          {"profile", profile}};
}
nlohmann::json Interval(const ModelStep& st) {
  return IntervalJson(st.interval, DescribeInterval(st));
}

// The next-test advice of a pass (null when there is none).
nlohmann::json AdviceJson(const NextTestAdvice& a);
nlohmann::json NextTestJson(const DiagnosisSummary& s) {
  if (s.next_test.empty()) return nullptr;
  return AdviceJson(s.next_test.front());
}
// What the recordings cannot see, and the further tests that would show it.
nlohmann::json RevealJson(const DiagnosisSummary& s) {
  nlohmann::json out = nlohmann::json::array();
  for (const RevealAdvice& r : s.reveal)
    out.push_back(
        {{"effect", r.effect},
         {"parameter", r.parameter},
         {"unit", r.unit},
         {"observable", r.observable},
         {"unresolved", r.unresolved},
         {"why", r.why},
         {"direct_measurement",
          r.direct_measurement.empty() ? nlohmann::json() : nlohmann::json(r.direct_measurement)},
         {"neutral", r.neutral},
         {"simulated", r.simulated},
         {"upper", r.upper},
         {"advice", AdviceJson(r.advice)},
         {"words", RevealWords(r)}});
  return out;
}
nlohmann::json AdviceJson(const NextTestAdvice& a) {
  nlohmann::json rows = nlohmann::json::array();
  for (const auto& r : a.rows) {
    nlohmann::json tests = nlohmann::json::array();
    for (const auto& [s3, layers] : r.test.tests)
      tests.push_back({{"sigma3_kPa", s3}, {"layers", layers}});
    rows.push_back(
        {{"kind", r.test.kind},
         {"test", r.test.words},
         {"tests", tests},
         {"deviator_stress", r.test.q},
         {"volumetric_strain", r.test.volumetric},
         {"separation_sd", r.ok ? nlohmann::json(r.separation) : nlohmann::json()},
         {"separation_before_refit_sd",
          r.ok ? nlohmann::json(r.separation_before_refit) : nlohmann::json()},
         {"windows", r.windows},
         {"runs", r.runs},
         {"detection_limit",
          std::isfinite(r.detection_limit) ? nlohmann::json(r.detection_limit) : nlohmann::json()},
         {"error", r.error}});
  }
  return {{"a", a.a.empty() ? nlohmann::json() : nlohmann::json(a.a)},
          {"b", a.b.empty() ? nlohmann::json() : nlohmann::json(a.b)},
          {"bic_a", a.bic_a},
          {"bic_b", a.bic_b},
          {"why", a.why},
          {"tests", rows},
          {"not_offered", a.not_offered},
          {"runs", a.runs},
          {"words", NextTestWords(a)}};
}

nlohmann::json Alternatives(const ModelStep& st) {
  nlohmann::json a = nlohmann::json::array();
  for (const auto& x : st.alternatives)
    a.push_back({{"effect", x.effect},
                 {"value", x.value},
                 {"bic_after", x.bic_after},
                 {"standard_error", x.se},
                 {"standard_error_method", x.se_method},
                 {"evaluations", x.evaluations}});
  return a;
}

nlohmann::json RmseList(const std::vector<TestFit>& fits) {
  nlohmann::json a = nlohmann::json::array();
  for (const auto& f : fits)
    a.push_back({{"sigma3_kPa", f.sigma3_kpa},
                 {"layers", f.layers},
                 {"rmse_kPa", f.rmse_kpa},
                 {"rmse_relative", f.rmse_relative},
                 {"peak_sim_kPa", f.peak_sim_kpa},
                 {"peak_lab_kPa", f.peak_lab_kpa},
                 {"peak_error_kPa", f.peak_error_kpa}});
  return a;
}

void WriteJson(const LabData& lab, const DiagnosisOptions& o, const DiagnosisSummary& s,
               const std::string& dir) {
  nlohmann::json j;
  j["lab_warnings"] = lab.warnings;
  j["located"] = nlohmann::json::array();
  j["windows"] = nlohmann::json::array();
  for (const auto& w : s.windows) {
    const nlohmann::json e = {
        {"sigma3_kPa", w.sigma3_kpa}, {"layers", w.layers},
        {"window", w.window},         {"strain_from", w.strain_from},
        {"strain_to", w.strain_to},   {"mean_residual_kPa", w.mean_residual_kpa},
        {"noise_kPa", w.noise_kpa},   {"exceeds_noise", w.exceeds},
        {"observable", w.observable}, {"held_out", w.held_out}};
    j["windows"].push_back(e);
    if (w.exceeds) j["located"].push_back(e);
  }
  j["ranking"] = nlohmann::json::array();
  for (const auto& c : s.ranking)
    j["ranking"].push_back(
        {{"effect", c.effect},
         {"parameter", c.parameter},
         {"unit", c.unit},
         {"statistic", c.statistic},
         {"p_value", c.p_value},
         {"explained_fraction", c.explained_fraction},
         {"estimate", c.estimate},
         {"estimate_se", c.estimate_se},
         {"fingerprint_step", c.step},
         {"fingerprint_rms_kPa", c.fingerprint_rms_kpa},
         {"signal_to_chaos", c.signal_to_chaos},
         {"fingerprint_method", c.fingerprint_method},
         {"above_chaos", c.above_chaos},
         {"identifiable", c.identifiable},
         {"admissible", c.admissible},
         {"fingerprint_ok", c.ok},
         {"error", c.error},
         {"explains", c.explains},
         {"detection_limit", std::isfinite(c.detection_limit) ? nlohmann::json(c.detection_limit)
                                                              : nlohmann::json(nullptr)},
         {"observable", c.observable},
         {"not_observable", c.not_observable}});
  if (s.verdict.empty()) {
    j["verdict"] = {{"effect", nullptr}};
  } else {
    const EffectRequest& v = s.verdict.front();
    j["verdict"] = {{"effect", v.name}, {"parameters", v.values}};
    nlohmann::json all = nlohmann::json::array();
    for (const auto& e : s.verdict) all.push_back({{"effect", e.name}, {"parameters", e.values}});
    j["verdict"]["all_effects"] = all;
  }
  j["steps"] = nlohmann::json::array();
  for (const auto& st : s.steps)
    j["steps"].push_back({{"effect", st.effect},
                          {"parameter", st.parameter},
                          {"value", st.value},
                          {"interval", Interval(st)},
                          {"standard_error", st.se},
                          {"standard_error_method", st.se_method},
                          {"bic_before", st.bic_before},
                          {"bic_after", st.bic_after},
                          {"bic_null_refit", st.null_evaluations > 0 ? nlohmann::json(st.bic_null)
                                                                     : nlohmann::json(nullptr)},
                          {"null_refit_evaluations", st.null_evaluations},
                          {"rmse_null_refit_kPa", RmseList(st.fits_null)},
                          {"kept", st.kept},
                          {"moved_by_profile", st.refit_by_profile},
                          {"mean_rmse_relative_before", st.mean_rmse_relative_before},
                          {"mean_rmse_relative_after", st.mean_rmse_relative_after},
                          {"curves_worse", st.curves_worse},
                          {"disagreement", st.disagreement},
                          {"evaluations", st.evaluations},
                          {"optimizer", st.optimizer_message},
                          {"rmse_kPa", RmseList(st.fits)},
                          {"alternatives", Alternatives(st)}});
  j["rmse_before_kPa"] = RmseList(s.before);
  j["rmse_after_kPa"] = RmseList(s.after);
  j["bic_before"] = s.bic_before;
  j["bic_after"] = s.bic_after;
  j["plain_words"] = s.plain_words;
  j["next_test"] = NextTestJson(s);
  j["reveal"] = RevealJson(s);
  j["compensation"] = CompensationJson(s.compensation);
  j["mimicked_by_free_parameters"] = s.mimicked;
  {
    nlohmann::json iv = nlohmann::json::array();
    for (const ParameterInterval& v : s.intervals)
      iv.push_back({{"parameter", v.parameter},
                    {"unit", v.unit},
                    {"value", v.value},
                    {"evaluations", v.evaluations},
                    {"interval", IntervalJson(v.interval, DescribeInterval(v.interval, v.unit))}});
    j["intervals"] = iv;
  }
  j["unconverged_calibration"] =
      s.unconverged.found ? nlohmann::json{{"bic_before", s.unconverged.bic_before},
                                           {"bic_after_null_refit", s.unconverged.bic_after},
                                           {"evaluations", s.unconverged.evaluations},
                                           {"strongest_candidate", s.unconverged.strongest},
                                           {"strongest_p_value", s.unconverged.strongest_p}}
                          : nlohmann::json(nullptr);
  if (s.held_pass.empty()) {
    j["held"] = nullptr;
  } else {
    const DiagnosisSummary& h = s.held_pass.front();
    nlohmann::json held = nlohmann::json::array(), steps = nlohmann::json::array();
    for (const auto& [name, v] : s.held) held.push_back({{"parameter", name}, {"value", v}});
    for (const auto& st : h.steps)
      steps.push_back({{"effect", st.effect},
                       {"parameter", st.parameter},
                       {"value", st.value},
                       {"interval", Interval(st)},
                       {"bic_before", st.bic_before},
                       {"bic_null_refit", st.bic_null},
                       {"bic_after", st.bic_after},
                       {"kept", st.kept},
                       {"disagreement", st.disagreement}});
    nlohmann::json verdict = nlohmann::json::array();
    for (const auto& e : h.verdict)
      verdict.push_back({{"effect", e.name}, {"parameters", e.values}});
    j["held"] = {{"parameters", held},
                 {"taken", s.held_taken},
                 {"bic_before", h.bic_before},
                 {"bic_after", h.bic_after},
                 {"verdict", verdict},
                 {"steps", steps},
                 {"rmse_before_kPa", RmseList(h.before)},
                 {"rmse_after_kPa", RmseList(h.after)},
                 {"next_test", NextTestJson(h)},
                 {"reveal", RevealJson(h)},
                 {"plain_words", h.plain_words}};
  }
  j["free"] = s.free;
  j["cross_validation"] = {{"hold_out", o.hold_out},
                           {"fitted", s.fitted_recordings},
                           {"held_out", s.held_out_recordings}};
  j["candidates"] = s.candidates;
  j["model_effects"] = s.model_effects;
  j["noise_sd_kPa"] = s.noise_sd_kpa;
  j["chaos_rms_kPa"] = s.chaos_rms_kpa;
  j["settings"] = {{"scale", o.scale},
                   {"strain", o.strain},
                   {"inertial_number", o.inertial_number},
                   {"packing_seeds", o.packing_seeds},
                   {"noise_seeds", o.noise_seeds},
                   {"fingerprint_scale", o.fingerprint_scale > 0 ? o.fingerprint_scale : o.scale},
                   {"fingerprint_seeds", !o.fingerprint_seeds.empty()
                                             ? o.fingerprint_seeds
                                             : std::vector<uint64_t>{o.noise_seeds.front()}},
                   {"alpha", o.alpha},
                   {"detection_power", o.detection_power},
                   {"free_step", o.free_step},
                   {"ceres_iterations", o.ceres_iterations},
                   {"null_refit", o.null_refit},
                   {"profile_points", o.profile_points},
                   {"profile_refits", o.profile_refits},
                   {"hold_implausible", o.hold_implausible},
                   {"next_tests", o.next_tests},
                   {"refit_candidates", o.refit_candidates},
                   {"flagged_refit_candidates", o.flagged_refit_candidates},
                   {"interval_level", o.interval_level},
                   {"min_signal_to_chaos", o.min_signal_to_chaos},
                   {"prescreen_signal_to_chaos", o.prescreen_signal_to_chaos},
                   {"linearised_boundary", o.linearised_boundary}};
  j["evaluations"] = s.evaluations;
  j["dem_runs"] = s.dem_runs;
  j["journal_hits"] = s.journal_hits;
  j["imported_runs"] = s.imported_runs;
  j["wall_time_s"] = s.wall_time_s;
  std::ofstream f(dir + "/diagnosis.json");
  f << j.dump(2) << "\n";
  if (!f) throw std::runtime_error("cannot write " + dir + "/diagnosis.json");
}

void Figures(const DiagnosisSummary& s, const std::string& dir) {
  HeatMap map{"Residual map before: simulation - recording",
              "axial strain (%)",
              "q residual (kPa)",
              {},
              {},
              {}};
  for (size_t t = 0; t < s.before.size(); ++t) {
    const TestFit& f = s.before[t];
    map.rows.push_back(TestName(f.sigma3_kpa, f.layers));
    std::vector<double> x;
    for (double e : f.grid) x.push_back(100 * e);
    map.x.push_back(x);
    map.z.push_back(s.residual_kpa[t]);
  }
  RenderHeatMap(map, dir, "residual_map");
  // Ranking: the score statistic per candidate (log scale would hide zero).
  PlotFigure rank{
      "Score test per candidate, in ranking order (admissible first)", "", "LM statistic", {}};
  PlotSeries bars{"LM", {}, {}, "impulses", "#1f77b4"};
  for (size_t k = 0; k < s.ranking.size(); ++k) {
    bars.x.push_back(static_cast<double>(k));
    bars.y.push_back(s.ranking[k].statistic);
    rank.xtics.push_back({static_cast<double>(k), s.ranking[k].effect});
  }
  bars.dash = 1;
  rank.series.push_back(bars);
  rank.xmin = -0.5;
  rank.xmax = s.ranking.size() - 0.5;
  rank.ymin = 0;
  rank.key = "top right";
  RenderFigure(rank, dir, "ranking");
  // Overlays per confining pressure: recordings, old fit, new fit.
  std::set<double> sigmas;
  for (const auto& f : s.before) sigmas.insert(f.sigma3_kpa);
  for (double s3 : sigmas) {
    PlotFigure fig{fmt::format("sigma3 = {:g} kPa: recordings, fit before and after", s3),
                   "axial strain (%)",
                   "deviator stress q (kPa)",
                   {}};
    for (size_t t = 0; t < s.before.size(); ++t) {
      const TestFit& b = s.before[t];
      if (b.sigma3_kpa != s3) continue;
      const char* c = kLayerColors[b.layers % 6];
      std::vector<double> x;
      for (double e : b.grid) x.push_back(100 * e);
      const std::string n = TestName(b.sigma3_kpa, b.layers);
      fig.series.push_back({n + " recorded", x, b.lab, "points", c});
      fig.series.push_back({n + " before", x, b.sim, "lines", c, 2});
      if (t < s.after.size()) fig.series.push_back({n + " after", x, s.after[t].sim, "lines", c});
    }
    fig.ymin = 0;
    RenderFigure(fig, dir, fmt::format("overlay_sigma3_{:g}kPa", s3));
  }
}

void WriteMarkdown(const LabData& lab, const DiagnosisOptions& o, const DiagnosisSummary& s,
                   const std::string& dir, bool figures) {
  std::FILE* f = OpenForWriting(dir + "/report.md");
  std::fprintf(f, "# Mismatch diagnosis\n\n%s\n\n", s.plain_words.c_str());
  std::fprintf(f, "Recordings: %s (%zu tests).\n\n", lab.source.c_str(), lab.tests.size());
  WriteLabImportNotes(lab, f);
  std::fprintf(f,
               "Model: scale %g, packing seed(s) %zu, noise floor from %zu other packing seeds "
               "and the recordings' scatter; %d evaluations, %zu DEM runs (%zu from the "
               "journal, %zu of them from a reused journal), %.0f s.\n\n",
               o.scale, o.packing_seeds.size(), o.noise_seeds.size(), s.evaluations, s.dem_runs,
               s.journal_hits, s.imported_runs, s.wall_time_s);
  if (o.fingerprint_scale > 0 && o.fingerprint_scale != o.scale)
    std::fprintf(f,
                 "Fingerprints (the free parameters' Jacobian, the candidates' responses, the "
                 "chaos probe and the pre-screen) from runs at the coarser scale %g on %zu "
                 "packing(s), against a base run there; the residuals, the noise floor and the "
                 "model step at scale %g.\n\n",
                 o.fingerprint_scale, o.fingerprint_seeds.empty() ? 1 : o.fingerprint_seeds.size(),
                 o.scale);
  if (!s.compensation.empty() || !s.mimicked.empty()) {
    std::fprintf(f, "## What the calibration may have absorbed\n\n");
    if (!s.compensation.empty()) {
      std::fprintf(f, "| free parameter | value | search range | limit |\n|---|---|---|---|\n");
      for (const auto& c : s.compensation)
        std::fprintf(f, "| %s | %.4g | [%g, %g] | %s |\n", c.parameter.c_str(), c.value, c.lower,
                     c.upper, c.reason.c_str());
      std::fprintf(f, "\n");
    }
    if (!s.mimicked.empty())
      std::fprintf(f,
                   "Candidates whose response the free parameters reproduce on these "
                   "recordings (not testable here): %s.\n\n",
                   fmt::format("{}", fmt::join(s.mimicked, ", ")).c_str());
  }
  if (!s.held_pass.empty()) {
    const DiagnosisSummary& h = s.held_pass.front();
    std::fprintf(f, "## Diagnosed again with the implausible parameters held\n\n");
    for (const auto& [name, v] : s.held) std::fprintf(f, "- %s held at %.4g\n", name.c_str(), v);
    std::fprintf(f,
                 "\nBIC at the held point %.2f, after its model steps %.2f (the calibrated "
                 "point: %.2f); %s.\n\n%s\n\n",
                 h.bic_before, h.bic_after, s.bic_before,
                 s.held_taken ? "**taken as the verdict**" : "not taken", h.plain_words.c_str());
    if (!h.steps.empty())
      std::fprintf(f,
                   "| effect | fitted value | interval | BIC null refit | BIC after | kept "
                   "|\n|---|---|---|---|---|---|\n");
    for (const auto& st : h.steps)
      std::fprintf(f, "| %s | %s = %.4g %s | %s | %.2f | %.2f | %s |\n", st.effect.c_str(),
                   st.parameter.c_str(), st.value, st.unit.c_str(), DescribeInterval(st).c_str(),
                   st.bic_null, st.bic_after, st.kept ? "yes" : "no");
    std::fprintf(f, "\n");
  }
  {
    const DiagnosisSummary& own = s.held_taken ? s.held_pass.front() : s;
    if (!own.next_test.empty()) {
      const NextTestAdvice& a = own.next_test.front();
      std::fprintf(f, "## The next test to run\n\n%s\n\n", NextTestWords(a).c_str());
      std::fprintf(f,
                   "Each further test simulated at both explanations' refitted points; the "
                   "separation is sqrt(sum over its strain windows of (difference of the window "
                   "means / their noise s.d.)^2), after the free parameters absorb what they can "
                   "of it without spoiling the present fit (%d runs).\n\n"
                   "| further test | separation (noise s.d.) | before the free parameters adjust "
                   "| windows |\n|---|---|---|---|\n",
                   a.runs);
      for (const auto& r : a.rows) {
        if (r.ok)
          std::fprintf(f, "| %s | %.3g | %.3g | %d |\n", r.test.words.c_str(), r.separation,
                       r.separation_before_refit, r.windows);
        else
          std::fprintf(f, "| %s | failed: %s | | |\n", r.test.words.c_str(), r.error.c_str());
      }
      std::fprintf(f, "\n");
      for (const auto& m : a.not_offered) std::fprintf(f, "- not offered: %s\n", m.c_str());
      std::fprintf(f, "\n");
    }
    if (!own.reveal.empty()) {
      std::fprintf(f,
                   "## What these recordings cannot see, and what would show it\n\n"
                   "Each candidate these recordings cannot see, simulated on the further tests "
                   "at its fingerprint's strength against the calibrated point; the separation "
                   "is what is left after the free parameters absorb what they can of the "
                   "difference on the present and the further windows, and the detection limit "
                   "(linearised) the strength at which it reaches t(1 - alpha/2) + t(power) "
                   "noise s.d.\n\n");
      for (const RevealAdvice& r : own.reveal) {
        std::fprintf(f,
                     "%s\n\n| further test | separation at %.3g %s (noise s.d.) | detection "
                     "limit (%s) |\n|---|---|---|\n",
                     RevealWords(r).c_str(), r.simulated, r.unit == "-" ? "" : r.unit.c_str(),
                     r.unit.c_str());
        for (const auto& row : r.advice.rows) {
          if (row.ok)
            std::fprintf(f, "| %s | %.3g | %s |\n", row.test.words.c_str(), row.separation,
                         std::isfinite(row.detection_limit)
                             ? fmt::format("{:.3g}", row.detection_limit).c_str()
                             : "none");
          else
            std::fprintf(f, "| %s | failed: %s | |\n", row.test.words.c_str(), row.error.c_str());
        }
        std::fprintf(f, "\n");
      }
    }
  }
  std::fprintf(f, "## 1. Where the simulation and the recordings differ\n\n");
  if (figures) std::fprintf(f, "![residual map](residual_map.png)\n\n");
  if (!s.held_out_recordings.empty()) {
    std::fprintf(f,
                 "Cross-validated (--hold-out %s): the free parameters fitted to the "
                 "recordings below, the mismatch located and the candidates tested on the "
                 "held-out ones alone, as errors of the fit's prediction (linearised on the "
                 "free parameters' Jacobian; the held-out windows' rows are marked "
                 "\"held out\").\n\n| recordings | role |\n|---|---|\n",
                 [&] {
                   std::string l;
                   for (const auto& h : o.hold_out) l += (l.empty() ? "" : ",") + h;
                   return l;
                 }()
                     .c_str());
    for (const auto& r : s.fitted_recordings) std::fprintf(f, "| %s | fitted |\n", r.c_str());
    for (const auto& r : s.held_out_recordings) std::fprintf(f, "| %s | held out |\n", r.c_str());
    std::fprintf(f, "\n");
  }
  std::fprintf(f,
               "Residuals of q in kPa; of the volumetric strain (where recorded), marked "
               "\"εv\", in 1e-3.\n\n"
               "| test | window | strain (%%) | mean residual (kPa) | noise s.d. (kPa) | beyond "
               "noise |\n|---|---|---|---|---|---|\n");
  for (const auto& w : s.windows)
    std::fprintf(f, "| %s%s%s | %s | %.1f–%.1f | %+.1f | %.1f | %s |\n",
                 TestName(w.sigma3_kpa, w.layers).c_str(),
                 w.observable == "volumetric_strain" ? " εv" : "", w.held_out ? " (held out)" : "",
                 w.window.c_str(), 100 * w.strain_from, 100 * w.strain_to, w.mean_residual_kpa,
                 w.noise_kpa, w.exceeds ? "**yes**" : "no");
  std::fprintf(f, "\n## 2. Which physics is missing: score test per candidate\n\n");
  if (figures) std::fprintf(f, "![ranking](ranking.png)\n\n");
  if (s.chaos_rms_kpa > 0)
    std::fprintf(f,
                 "Chaos probe: a 1e-9 move of the free parameters changes the fingerprint seed's "
                 "curves by %.2f kPa rms; a candidate whose fingerprint is under %.3g times that "
                 "is not tested (its \"fingerprint\" is mostly trajectory divergence). The "
                 "boundary effects' fingerprints are linearised from the base run (the change "
                 "of the confining stress times dq/dsigma3 across the recorded pressures): no "
                 "second run, so no divergence and no screen.%s\n\n",
                 s.chaos_rms_kpa, o.min_signal_to_chaos,
                 o.prescreen_signal_to_chaos > 0
                     ? fmt::format(" Pre-screen: the other candidates ran first on the tests at "
                                   "the middle recorded sigma3; those under {:.3g} times the "
                                   "chaos there were not run on the rest.",
                                   o.prescreen_signal_to_chaos)
                           .c_str()
                     : "");
  std::fprintf(
      f,
      "Free parameters projected out: %s. When the effect is absent LM ~ F(1, nu), nu from "
      "the %zu noise seeds and the recordings' scatter (Welch-Satterthwaite).\n\n"
      "| rank | effect | LM | p | explained | linearised estimate | fingerprint rms "
      "(kPa) | note |\n|---|---|---|---|---|---|---|---|\n",
      fmt::format("{}", fmt::join(s.free, ", ")).c_str(), o.noise_seeds.size());
  for (size_t k = 0; k < s.ranking.size(); ++k) {
    const auto& c = s.ranking[k];
    std::string note = !c.ok             ? "fingerprint run failed: " + c.error
                       : !c.identifiable ? "not identifiable (free parameters reproduce it)"
                       : c.fingerprint_method == "prescreened"
                           ? fmt::format(
                                 "pre-screened: on the middle sigma3's tests its response is "
                                 "{:.3g} x the chaos there (under {:.3g}): not run on the others, "
                                 "not tested",
                                 c.signal_to_chaos, o.prescreen_signal_to_chaos)
                       : !c.above_chaos ? fmt::format(
                                              "response {:.2g} x the chaos of a 1e-9 move: not "
                                              "told from chaos",
                                              c.signal_to_chaos)
                       : !c.admissible ? "wrong sign (the data ask for less than none)"
                       : c.explains.empty()
                           ? ""
                           : "explains " + fmt::format("{}", fmt::join(c.explains, "; "));
    if (c.fingerprint_method == "linearised")
      note = "fingerprint linearised from the base run" + (note.empty() ? "" : "; " + note);
    if (c.fingerprint_method == "prescreened") {  // never tested: no statistic to show
      std::fprintf(f, "| %zu | %s | – | – | – | – | %.2f (pre-screen tests) | %s |\n", k + 1,
                   c.effect.c_str(), c.fingerprint_rms_kpa, note.c_str());
      continue;
    }
    std::fprintf(f, "| %zu | %s | %.3g | %.2g | %.0f%% | %s = %.3g ± %.2g %s | %.2f | %s |\n",
                 k + 1, c.effect.c_str(), c.statistic, c.p_value, 100 * c.explained_fraction,
                 c.parameter.c_str(), c.estimate, c.estimate_se, c.unit.c_str(),
                 c.fingerprint_rms_kpa, note.c_str());
  }
  // What these recordings can and cannot reveal: the power side of the test.
  std::fprintf(f,
               "\n### Detection limits: what these recordings can reveal\n\nThe smallest "
               "strength each candidate's score test detects at alpha = %.3g with %.0f%% "
               "power, from the measured noise and its fingerprint with the free parameters "
               "projected out (linearised at the fingerprint step), against the effect's "
               "typical strength (demcal effects).\n\n| effect | detection limit | typical: "
               "detected? | admissible up to | observable |\n|---|---|---|---|---|\n",
               o.alpha, 100 * o.detection_power);
  for (const auto& c : s.ranking) {
    const EffectDefinition* d = FindEffect(c.effect);
    const std::string limit =
        std::isfinite(c.detection_limit)
            ? fmt::format("{} = {:.3g} {}", c.parameter, c.detection_limit, c.unit)
            : "none (no strength detected)";
    std::string typical = "-";
    if (d) {
      const double v = d->parameters.front().typical;
      typical = fmt::format(
          "{:.3g}{}: {}", v, c.unit.empty() || c.unit == "-" ? "" : " " + c.unit,
          c.observable && std::isfinite(c.detection_limit) && c.detection_limit <= v ? "yes"
                                                                                     : "no");
    }
    std::fprintf(
        f, "| %s | %s | %s | %s | %s |\n", c.effect.c_str(), limit.c_str(), typical.c_str(),
        d ? fmt::format("{:.3g} {}", d->parameters.front().upper, c.unit).c_str() : "-",
        c.observable ? "yes"
                     : ("**not observable in these recordings**: " + c.not_observable).c_str());
  }
  if (!s.intervals.empty()) {
    std::fprintf(f,
                 "\n## Intervals asked for (--interval)\n\nFrom each parameter's profile at "
                 "the calibrated point (the others following it to first order), as a refitted "
                 "effect's.\n\n| parameter | calibrated | interval | how |\n|---|---|---|---|\n");
    for (const ParameterInterval& v : s.intervals)
      std::fprintf(f, "| %s | %.4g %s | %s | %s |\n", v.parameter.c_str(), v.value, v.unit.c_str(),
                   v.interval.method == "profile"
                       ? fmt::format("{:.3g} to {:.3g}{}{}", v.interval.lo, v.interval.hi,
                                     v.interval.open_below ? " (open below)" : "",
                                     v.interval.open_above ? " (open above)" : "")
                             .c_str()
                       : "-",
                   v.interval.method.c_str());
  }
  std::fprintf(f, "\n## 3. Model: candidates switched on and refitted (Ceres)\n\n");
  if (s.steps.empty() && s.unconverged.found)
    std::fprintf(f,
                 "No candidate was significant at the calibrated point. The free parameters "
                 "refitted without any further effect (%d evaluations) lower BIC from %.2f to "
                 "%.2f, and there no candidate is significant either (the strongest, %s, p = "
                 "%.3g): the calibration had not reached its optimum. params_after.toml is that "
                 "refit.\n",
                 s.unconverged.evaluations, s.unconverged.bic_before, s.unconverged.bic_after,
                 s.unconverged.strongest.c_str(), s.unconverged.strongest_p);
  else if (s.steps.empty() && o.max_effects == 0)
    std::fprintf(f, "No model step was asked for (--max-effects 0 or --limits-only).\n");
  else if (s.steps.empty())
    std::fprintf(f, "No candidate was significant; nothing refitted.\n");
  else
    std::fprintf(f,
                 "| effect | fitted value | interval | linearised s.e. (how) | BIC before | BIC of "
                 "the null refit (without "
                 "it) | BIC after | mean RMSE / peak before → after (curves worse) | kept "
                 "|\n|---|---|---|---|---|---|---|---|---|\n");
  for (const auto& st : s.steps)
    std::fprintf(f,
                 "| %s | %s = %.4g %s | %s | %.2g (%s) | %.2f | %.2f | %.2f | %.1f%% → %.1f%% (%d "
                 "of %zu) | %s |\n",
                 st.effect.c_str(), st.parameter.c_str(), st.value, st.unit.c_str(),
                 DescribeInterval(st).c_str(), st.se, st.se_method.c_str(), st.bic_before,
                 st.bic_null, st.bic_after, 100 * st.mean_rmse_relative_before,
                 100 * st.mean_rmse_relative_after, st.curves_worse, st.fits.size(),
                 st.kept ? "yes" : "no");
  for (const auto& st : s.steps)
    if (!st.disagreement.empty())
      std::fprintf(f, "\n**%s:** %s.\n", st.effect.c_str(), st.disagreement.c_str());
  if (!s.steps.empty()) {
    // Per curve, in the user's terms: before the diagnosis and after each step.
    std::fprintf(f, "\n| test | RMSE / peak before");
    for (const auto& st : s.steps) std::fprintf(f, " | with %s", st.effect.c_str());
    std::fprintf(f, " |\n|---|---");
    for (size_t k = 0; k < s.steps.size(); ++k) std::fprintf(f, "|---");
    std::fprintf(f, "|\n");
    for (size_t t = 0; t < s.before.size(); ++t) {
      std::fprintf(f, "| %g kPa, %d layer(s) | %.1f%%", s.before[t].sigma3_kpa, s.before[t].layers,
                   100 * s.before[t].rmse_relative);
      for (const auto& st : s.steps)
        std::fprintf(f, " | %s",
                     t < st.fits.size()
                         ? fmt::format("{:.1f}%", 100 * st.fits[t].rmse_relative).c_str()
                         : "–");
      std::fprintf(f, " |\n");
    }
  }
  for (const auto& st : s.steps)
    for (const auto& a : st.alternatives)
      std::fprintf(f,
                   "\nAlso refitted at the step of %s: %s (value %.4g, s.e. %.2g (%s), BIC "
                   "%.2f), not taken: its BIC is higher.\n",
                   st.effect.c_str(), a.effect.c_str(), a.value, a.se, a.se_method.c_str(),
                   a.bic_after);
  if (!s.steps.empty())
    std::fprintf(f,
                 "\nAn effect is kept when its refit lowers BIC by %.3g or more below both the "
                 "start and the null refit (the same Ceres refit of the free parameters without "
                 "it): on a chaotic objective a refit alone finds a luckier point.\n",
                 o.min_bic_drop);
  std::fprintf(f,
               "\nBIC = N ln(S/N) + k ln N over the N test windows (S: sum of squared window-mean "
               "residuals; points inside a window are strongly correlated, so windows count as "
               "observations).\n");
  std::fprintf(f,
               "\n## 4. Before and after\n\n| test | RMSE before (kPa) | RMSE after (kPa) | "
               "peak error before (kPa) | peak error after (kPa) |\n|---|---|---|---|---|\n");
  for (size_t t = 0; t < s.before.size(); ++t) {
    const TestFit& b = s.before[t];
    const TestFit& a = t < s.after.size() ? s.after[t] : b;
    std::fprintf(f, "| %s | %.1f (%.1f%%) | %.1f (%.1f%%) | %+.1f | %+.1f |\n",
                 TestName(b.sigma3_kpa, b.layers).c_str(), b.rmse_kpa, 100 * b.rmse_relative,
                 a.rmse_kpa, 100 * a.rmse_relative, b.peak_error_kpa, a.peak_error_kpa);
  }
  std::fprintf(f, "\nBIC %.2f -> %.2f.\n\n", s.bic_before, s.bic_after);
  if (figures) {
    std::set<double> sigmas;
    for (const auto& b : s.before) sigmas.insert(b.sigma3_kpa);
    for (double s3 : sigmas)
      std::fprintf(f, "![sigma3 = %g kPa](overlay_sigma3_%gkPa.png)\n", s3, s3);
  }
  std::fprintf(f,
               "\nRefitted parameters: `params_after.toml`, with the model's effects and "
               "the kept ones (use with `--params`).\n");
  std::fclose(f);
}
}  // namespace

void WriteDiagnosisReport(const LabData& lab, const DiagnosisOptions& o, const DiagnosisSummary& s,
                          const std::string& dir, bool figures) {
  WriteJson(lab, o, s, dir);
  {
    std::ofstream p(dir + "/params_after.toml");
    p << FormatParamsToml(s.params_after);
    if (!p) throw std::runtime_error("cannot write " + dir + "/params_after.toml");
  }
  if (figures) Figures(s, dir);
  WriteMarkdown(lab, o, s, dir, figures);
}

NextTestAdvice ReadNextTestAdvice(const std::string& path) {
  std::ifstream in(path);
  if (!in)
    throw std::invalid_argument(
        "cannot read " + path +
        "; give the diagnosis.json of the diagnosis whose advice to follow");
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(in);
  } catch (const std::exception& e) {
    throw std::invalid_argument(path + " is not a diagnosis.json: " + e.what());
  }
  // The verdict's own pass: the held pass's when it was taken.
  const nlohmann::json* own = &j;
  if (j.contains("held") && j["held"].is_object() && j["held"].value("taken", false))
    own = &j["held"];
  if (!own->contains("next_test") || (*own)["next_test"].is_null())
    throw std::invalid_argument(path +
                                " has no next-test advice: that diagnosis separated its "
                                "explanations, or ran with --next-tests none");
  const nlohmann::json& n = (*own)["next_test"];
  NextTestAdvice a;
  try {
    a.a = n.at("a").get<std::string>();
    a.b = n.at("b").is_null() ? "" : n.at("b").get<std::string>();
    a.bic_a = n.at("bic_a").get<double>();
    a.bic_b = n.at("bic_b").get<double>();
    a.why = n.at("why").get<std::string>();
    for (const auto& r : n.at("tests")) {
      NextTestRow row;
      row.test.kind = r.at("kind").get<std::string>();
      row.test.words = r.at("test").get<std::string>();
      for (const auto& t : r.at("tests"))
        row.test.tests.emplace_back(t.at("sigma3_kPa").get<double>(), t.at("layers").get<int>());
      row.test.q = r.at("deviator_stress").get<bool>();
      row.test.volumetric = r.at("volumetric_strain").get<bool>();
      row.ok = !r.at("separation_sd").is_null();
      if (row.ok) {
        row.separation = r.at("separation_sd").get<double>();
        row.separation_before_refit = r.at("separation_before_refit_sd").get<double>();
      }
      row.error = r.value("error", "");
      a.rows.push_back(row);
    }
  } catch (const nlohmann::json::exception& e) {
    throw std::invalid_argument(path + ": its next_test advice is incomplete (" + e.what() +
                                "); rerun that diagnosis with this demcal");
  }
  if (a.rows.empty() || !a.rows.front().ok)
    throw std::invalid_argument(path + ": its advice simulated no further test successfully");
  return a;
}

}  // namespace demcal
