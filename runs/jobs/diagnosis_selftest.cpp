#include "diagnosis_selftest.h"

#include <fmt/format.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <set>
#include <stdexcept>

#include "calibrate/calibration/calibration_config.h"
#include "calibrate/diagnosis/next_test.h"
#include "kernel/stop_request.h"
#include "objectives/hold_out.h"
#include "objectives/lab_data.h"
#include "objectives/lab_import.h"
#include "runs/files/output_file.h"
#include "runs/jobs/calibration_job.h"
#include "runs/jobs/synthetic_lab.h"

namespace demcal {

bool SelftestOptions::IsValid(std::string* error) const {
  auto fail = [&](const std::string& m) {
    if (error) *error = m;
    return false;
  };
  for (const auto& e : effects)
    if (!FindEffect(e)) return fail("unknown effect '" + e + "' (see demcal effects)");
  if (!(strength > 0)) return fail("strength must be positive (x the effect's typical value)");
  if (sigma3_kpa.empty() || layers.empty()) return fail("give confining pressures and layers");
  for (uint64_t s : truth_seeds)
    for (uint64_t p : diagnosis.packing_seeds)
      if (s == p && !common_packings)
        return fail(
            "the recordings' seeds must differ from the model's packing seeds (or give "
            "--common-packings for recordings on the model's own packings)");
  if (common_packings && truth_seeds != diagnosis.packing_seeds)
    return fail("with common_packings the recordings' seeds must be the model's packing seeds");
  if (calibration_iterations < 1) return fail("calibration_iterations must be at least 1");
  for (const auto& e : EffectTable()) {
    if (!effects.empty() && std::find(effects.begin(), effects.end(), e.name) == effects.end())
      continue;
    const EffectParameter& q = e.parameters.front();
    if (q.neutral + strength * q.typical > q.upper)
      return fail("strength " + std::to_string(strength) + " puts " + e.name + "." + q.name +
                  " above its bound " + std::to_string(q.upper) + "; lower --strength");
  }
  return diagnosis.IsValid(error);
}

namespace {

double Since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

double PooledRmse(const std::vector<TestFit>& fits) {
  double s = 0;
  size_t n = 0;
  for (const auto& f : fits)
    for (size_t k = 0; k < f.grid.size(); ++k) {
      s += (f.sim[k] - f.lab[k]) * (f.sim[k] - f.lab[k]);
      ++n;
    }
  return n ? std::sqrt(s / n) : 0;
}

// A short calibration without the effect: the diagnosis's free parameters,
// Ceres from the true values, on the recordings.
ModelParameters CalibrateWithout(const LabData& lab, const std::string& lab_text,
                                 const SelftestOptions& o, const std::string& dir) {
  CalibrationConfig c = DefaultCalibrationConfig();
  c.scale = o.diagnosis.scale;
  c.strain = o.diagnosis.strain;
  c.inertial_number = o.diagnosis.inertial_number;
  c.packing_seeds = o.diagnosis.packing_seeds;
  c.noise_probes = 0;
  c.robustness_seeds.clear();
  SpaceFromParams(o.truth, &c.space);
  const bool reinforced =
      std::any_of(lab.tests.begin(), lab.tests.end(), [](const auto& t) { return t.layers > 0; });
  c.stages = {"clay"};
  if (reinforced) c.stages.push_back("interface");
  for (const char* name : {"clay", "interface"}) {
    StageConfig& st = c.stage.at(name);
    st.sigma3_kpa.clear();
    st.optimizer.global = "none";
    st.optimizer.local = "ceres";
    st.optimizer.ceres_iterations = o.calibration_iterations;
    st.optimizer.derivative_step = o.diagnosis.free_step;
    st.optimizer.target_objective = 0;
  }
  CalibrationRunOptions ro;
  ro.out_dir = dir;
  ro.cache_dir = o.diagnosis.cache_dir;
  ro.workers = o.diagnosis.workers;
  ro.quiet = o.diagnosis.quiet;
  ro.report = false;
  ro.resume = o.diagnosis.resume;
  ro.data_identity = lab_text;
  // Cross-validated: the calibration does not see what the diagnosis holds out.
  if (!o.diagnosis.hold_out.empty()) {
    std::string sel;
    for (const auto& h : o.diagnosis.hold_out) sel += (sel.empty() ? "" : ",") + h;
    ro.data_identity += "\nhold-out: " + sel;
  }
  const CalibrationSummary s = RunCalibration(
      c,
      o.diagnosis.hold_out.empty() ? lab
                                   : WithoutHeldOut(lab, ResolveHoldOut(lab, o.diagnosis.hold_out)),
      TensileTarget{}, ro);
  return ParamsFromSpace(s.calibrated);
}

void WriteReport(const SelftestOptions& o, const SelftestSummary& s) {
  nlohmann::json j;
  j["cases"] = nlohmann::json::array();
  for (const auto& c : s.cases)
    j["cases"].push_back(
        {{"concealed", c.concealed.empty() ? nullptr : nlohmann::json(c.concealed)},
         {"parameter", c.parameter},
         {"truth_value", c.truth_value},
         {"named", c.named.empty() ? nullptr : nlohmann::json(c.named)},
         {"recovered", c.recovered},
         {"recovered_se",
          c.named.empty() ? nlohmann::json(nullptr) : nlohmann::json(c.recovered_se)},
         {"se_method", c.named.empty() ? nlohmann::json(nullptr) : nlohmann::json(c.se_method)},
         {"interval", c.named.empty() ? nlohmann::json(nullptr)
                                      : nlohmann::json({{"lo", c.interval_lo},
                                                        {"hi", c.interval_hi},
                                                        {"words", c.interval_words}})},
         {"truth_in_interval", c.truth_in_interval},
         {"rmse_before_kPa", c.rmse_before_kpa},
         {"rmse_after_kPa", c.rmse_after_kpa},
         {"named_right", c.named_right},
         {"rmse_halved", c.rmse_halved},
         {"recovered_within_25pct", c.recovered_ok},
         {"passed", c.passed},
         {"reported_unseen", c.reported_unseen},
         {"reported_test", c.reported_test},
         {"reported_detection_limit",
          std::isnan(c.reported_limit) ? nlohmann::json() : nlohmann::json(c.reported_limit)},
         {"passed_issue30", c.passed_issue30},
         {"top_ranked", c.top_ranked},
         {"top_statistic", c.top_statistic},
         {"top_p_value", c.top_p},
         {"next_test",
          c.advised ? nlohmann::json(
                          {{"a", c.next_a},
                           {"b", c.next_b.empty() ? nlohmann::json() : nlohmann::json(c.next_b)},
                           {"test", c.next_test},
                           {"expected_separation_sd", c.next_expected_sd},
                           {"bic_gap_before", c.gap_before},
                           {"followed", c.followed},
                           {"bic_gap_after", std::isnan(c.gap_after) ? nlohmann::json()
                                                                     : nlohmann::json(c.gap_after)},
                           {"named_after", c.next_named},
                           {"recovered_after", std::isnan(c.next_recovered)
                                                   ? nlohmann::json()
                                                   : nlohmann::json({{"value", c.next_recovered},
                                                                     {"lo", c.next_lo},
                                                                     {"hi", c.next_hi}})},
                           {"truth_in_interval_after", c.next_truth_in_interval},
                           {"error", c.next_error}})
                    : nlohmann::json()},
         {"detection_limit_check",
          c.limit_checked
              ? nlohmann::json({{"p_value", c.concealed_p},
                                {"detection_limit", std::isfinite(c.concealed_limit)
                                                        ? nlohmann::json(c.concealed_limit)
                                                        : nlohmann::json("infinite")},
                                {"detected", c.concealed_detected},
                                {"agrees_with_limit", c.limit_agrees}})
              : nlohmann::json()},
         {"dem_runs", c.dem_runs},
         {"wall_time_s", c.wall_time_s}});
  j["passed"] = s.passed;
  j["passed_issue30"] = s.passed_issue30;
  j["wall_time_s"] = s.wall_time_s;
  j["settings"] = {{"scale", o.diagnosis.scale},
                   {"strain", o.diagnosis.strain},
                   {"sigma3_kPa", o.sigma3_kpa},
                   {"layers", o.layers},
                   {"strength", o.strength},
                   {"noise_kPa", o.noise_kpa},
                   {"volumetric", o.volumetric},
                   {"noise_volumetric",
                    o.volumetric ? nlohmann::json(o.noise_volumetric) : nlohmann::json(nullptr)},
                   {"truth_seeds", o.truth_seeds},
                   {"common_packings", o.common_packings},
                   {"packing_seeds", o.diagnosis.packing_seeds},
                   {"noise_seeds", o.diagnosis.noise_seeds},
                   {"calibrate", o.calibrate}};
  {
    std::ofstream f(o.out_dir + "/selftest.json");
    f << j.dump(2) << "\n";
  }
  std::FILE* f = OpenForWriting(o.out_dir + "/selftest.md");
  std::fprintf(f,
               "# Diagnosis self-test\n\nRecordings by demcal at scale %g (tests: sigma3 %s kPa "
               "x layers %s; packing seed(s) of the recordings %s), noise "
               "s.d. %g kPa%s, each concealed effect at %g x its typical value; %s; then "
               "`demcal diagnose`. %d of %zu cases pass (%.0f s).\n\n",
               o.diagnosis.scale, fmt::format("{}", fmt::join(o.sigma3_kpa, ", ")).c_str(),
               fmt::format("{}", fmt::join(o.layers, ", ")).c_str(),
               o.common_packings ? "are the model's own (--common-packings: no packing noise "
                                   "between them)"
                                 : "differ from the model's",
               o.noise_kpa,
               o.volumetric ? fmt::format("; volumetric strain recorded too (noise s.d. {:g})",
                                          o.noise_volumetric)
                                  .c_str()
                            : "",
               o.strength,
               o.calibrate ? "calibrated without it (Ceres on the free parameters)"
                           : "diagnosed at the true parameters",
               s.passed, s.cases.size(), s.wall_time_s);
  // Confusion matrix: rows concealed, columns named.
  std::vector<std::string> cols;
  for (const auto& c : s.cases)
    if (std::find(cols.begin(), cols.end(), c.concealed) == cols.end()) cols.push_back(c.concealed);
  for (const auto& c : s.cases)
    if (std::find(cols.begin(), cols.end(), c.named) == cols.end()) cols.push_back(c.named);
  auto label = [](const std::string& n) { return n.empty() ? std::string("(none)") : n; };
  std::fprintf(f, "## Confusion matrix (rows: concealed, columns: named)\n\n| concealed |");
  for (const auto& c : cols) std::fprintf(f, " %s |", label(c).c_str());
  std::fprintf(f, "\n|---|");
  for (size_t k = 0; k < cols.size(); ++k) std::fprintf(f, "---|");
  std::fprintf(f, "\n");
  for (const auto& c : s.cases) {
    std::fprintf(f, "| %s |", label(c.concealed).c_str());
    for (const auto& col : cols) std::fprintf(f, " %s |", col == c.named ? "1" : "");
    std::fprintf(f, "\n");
  }
  std::fprintf(
      f,
      "\n## Recovery\n\n| concealed | parameter | true | recovered [interval] | error | truth "
      "inside the interval | RMSE before (kPa) | RMSE after (kPa) | top-ranked (LM, p) | named | "
      "halved | within 25%% | pass |\n|---|---|---|---|---|---|---|---|---|---|---|---|---|\n");
  for (const auto& c : s.cases) {
    const bool right = !c.concealed.empty() && c.named == c.concealed;
    const std::string err =
        right ? fmt::format("{:+.0f}%", 100 * (c.recovered / c.truth_value - 1)) : "–";
    const std::string rec = c.named.empty() ? "–"
                                            : fmt::format("{:.4g} [{:.3g}, {:.3g}]", c.recovered,
                                                          c.interval_lo, c.interval_hi);
    std::fprintf(
        f,
        "| %s | %s | %.4g | %s | %s | %s | %.2f | %.2f | %s (%.3g, %.2g) | %s | %s | %s | "
        "%s |\n",
        label(c.concealed).c_str(), c.parameter.c_str(), c.truth_value, rec.c_str(), err.c_str(),
        right ? (c.truth_in_interval ? "yes" : "no") : "–", c.rmse_before_kpa, c.rmse_after_kpa,
        c.top_ranked.c_str(), c.top_statistic, c.top_p, c.named_right ? "yes" : "no",
        c.concealed.empty() ? "–" : (c.rmse_halved ? "yes" : "no"),
        c.concealed.empty() ? "–" : (c.recovered_ok ? "yes" : "no"), c.passed ? "**yes**" : "no");
  }
  std::fprintf(f,
               "\n## Named right, or said unseen with the test that would show it\n\n"
               "%d of %zu cases pass by this rule: nothing named without an effect; with one, "
               "named right with the truth inside its reported interval, or nothing named and "
               "the effect reported as unseen in these recordings with a further test that "
               "detects it at the concealed strength (or one of an unseparated pair with a "
               "test 2 s.d. apart).\n\n| concealed | named | truth inside the interval | "
               "reported unseen, with the test | detection limit with it | pass |\n"
               "|---|---|---|---|---|---|\n",
               s.passed_issue30, s.cases.size());
  for (const auto& c : s.cases)
    std::fprintf(
        f, "| %s | %s | %s | %s | %s | %s |\n", label(c.concealed).c_str(), label(c.named).c_str(),
        c.named.empty() || c.concealed.empty() ? "–"
        : c.truth_in_interval                  ? "yes"
                                               : "no",
        c.reported_unseen ? c.reported_test.c_str() : "–",
        std::isnan(c.reported_limit) ? "–" : fmt::format("{:.3g}", c.reported_limit).c_str(),
        c.passed_issue30 ? "**yes**" : "no");
  if (std::any_of(s.cases.begin(), s.cases.end(), [](const auto& c) { return c.advised; })) {
    std::fprintf(f,
                 "\n## The next test, followed\n\nWhere the top two explanations were not "
                 "separated, the advised test recorded at the truth and added, the pair refitted "
                 "on it. BIC gap: b's BIC - a's (positive prefers a; separated at |gap| >= 6).\n\n"
                 "| concealed | a | b | advised test | expected separation (s.d.) | BIC gap "
                 "before | BIC gap with it | named with it | its value [95%% interval] | truth "
                 "inside |\n|---|---|---|---|---|---|---|---|---|---|\n");
    for (const auto& c : s.cases) {
      if (!c.advised) continue;
      const std::string after =
          !c.followed ? (o.follow_next_test ? "failed: " + c.next_error : "not followed")
          : std::isnan(c.gap_after) ? c.next_error
                                    : fmt::format("{:.2f}", c.gap_after);
      const bool got = !std::isnan(c.next_recovered);
      std::fprintf(
          f, "| %s | %s | %s | %s | %.3g | %.2f | %s | %s | %s | %s |\n",
          label(c.concealed).c_str(), c.next_a.c_str(),
          c.next_b.empty() ? "(no effect)" : c.next_b.c_str(), c.next_test.c_str(),
          c.next_expected_sd, c.gap_before, after.c_str(), label(c.next_named).c_str(),
          got ? fmt::format("{:.3g} [{:.3g}, {:.3g}]", c.next_recovered, c.next_lo, c.next_hi)
                    .c_str()
              : "–",
          got ? (c.next_truth_in_interval ? "**yes**" : "no") : "–");
    }
  }
  if (std::any_of(s.cases.begin(), s.cases.end(), [](const auto& c) { return c.limit_checked; })) {
    std::fprintf(f,
                 "\n## Detection limits checked\n\nThe score test on the concealed effect at the "
                 "calibrated point (before any model step) against the detection limit it "
                 "reports for these recordings (alpha %g, power %g): detected at a truth at or "
                 "above the limit, not below it.\n\n| concealed | truth | detection limit | "
                 "truth / limit | p | detected | agrees |\n|---|---|---|---|---|---|---|\n",
                 o.diagnosis.alpha, o.diagnosis.detection_power);
    for (const auto& c : s.cases) {
      if (!c.limit_checked) continue;
      const bool finite = std::isfinite(c.concealed_limit);
      std::fprintf(
          f, "| %s | %.4g | %s | %s | %.2g | %s | %s |\n", c.concealed.c_str(), c.truth_value,
          finite ? fmt::format("{:.3g}", c.concealed_limit).c_str() : "not observable",
          finite ? fmt::format("{:.2f}", c.truth_value / c.concealed_limit).c_str() : "–",
          c.concealed_p, c.concealed_detected ? "yes" : "no", c.limit_agrees ? "**yes**" : "no");
    }
  }
  std::set<std::string> methods;
  for (const auto& c : s.cases)
    if (!c.se_method.empty()) methods.insert(c.se_method);
  if (!methods.empty())
    std::fprintf(f, "\nIntervals from the profile (ModelStep); linearised standard errors: %s.\n",
                 fmt::format("{}", fmt::join(methods, "; ")).c_str());
  std::fclose(f);
}

// Follows the case's advice: the advised recording at the truth (the
// recorded tests again with the volume change, or the new test appended),
// then a diagnosis on it with the pair as the only candidates, both
// refitted. Fills the case's gaps.
void FollowAdvice(const SelftestOptions& o, const SyntheticLabOptions& so, const LabData& lab,
                  const ModelParameters& start, const DiagnosisJobOptions& d,
                  const DiagnosisSummary& ds, const std::string& dir, SelftestCase* c) {
  const DiagnosisSummary& own = ds.held_taken ? ds.held_pass.front() : ds;
  // The advice on the step's pair, or else the reveal's on an effect the
  // step refitted and could not resolve from no effect (its BICs the step's).
  NextTestAdvice adv;
  if (!own.next_test.empty()) {
    adv = own.next_test.front();
  } else {
    for (const RevealAdvice& r : own.reveal) {
      if (!r.unresolved) continue;
      adv = r.advice;
      for (const ModelStep& st : own.steps)
        if (st.effect == r.effect) {
          adv.bic_a = st.bic_after;
          adv.bic_b = st.bic_null;
          break;
        }
      break;
    }
  }
  if (adv.rows.empty() || !adv.rows.front().ok) return;
  const NextTestOption& t = adv.rows.front().test;
  c->advised = true;
  c->next_a = adv.a;
  c->next_b = adv.b;
  c->next_test = t.words;
  c->next_expected_sd = adv.rows.front().separation;
  c->gap_before = adv.bic_b - adv.bic_a;
  if (!o.follow_next_test) return;
  SyntheticLabOptions sx = so;
  LabData more;
  if (t.kind == "volume_change") {
    sx.volumetric = true;
    more = ParseLabCsv(MakeSyntheticLab(o.truth, sx).csv, dir + "/lab_next.csv");
  } else {
    sx.sigma3_kpa.clear();
    sx.layers.clear();
    for (const auto& [s3, layers] : t.tests) {
      sx.sigma3_kpa.push_back(s3);
      sx.layers.push_back(layers);
    }
    sx.noise_seed = so.noise_seed + 1000;  // the new test's own noise
    const SyntheticLab extra = MakeSyntheticLab(o.truth, sx);
    {
      std::ofstream f(dir + "/lab_next_extra.csv");
      f << extra.csv;
    }
    more = lab;
    for (const auto& rec : ParseLabCsv(extra.csv, dir + "/lab_next_extra.csv").tests)
      more.tests.push_back(rec);
  }
  if (const std::string miss = MissingForAdvisedTest(more, t); !miss.empty()) {
    c->next_error = miss;
    return;
  }
  DiagnosisJobOptions d2 = d;
  static_cast<DiagnosisOptions&>(d2) = FollowAdviceOptions(d, adv.a, adv.b);
  d2.out_dir = dir + "/diagnose_next";
  d2.free.clear();  // the default for the new recordings (grid friction with a grid)
  if (!d.free.empty()) {
    d2.free = d.free;
    const bool grid = std::any_of(more.tests.begin(), more.tests.end(),
                                  [](const auto& r) { return r.layers > 0; });
    if (grid &&
        std::find(d2.free.begin(), d2.free.end(), "interface.grid_soil_friction") == d2.free.end())
      d2.free.push_back("interface.grid_soil_friction");
  }
  d2.data_identity = d.data_identity + "\nnext test: " + t.words;
  try {
    const DiagnosisSummary f = RunDiagnosis(more, start, d2);
    c->followed = true;
    c->next_named = f.verdict.empty() ? "" : f.verdict.front().name;
    c->gap_after = PairBicGap(f, adv.a, adv.b, &c->next_error);
    for (const auto& st : f.steps)
      if (st.kept && st.effect == c->concealed && st.interval.method == "profile") {
        c->next_recovered = st.value;
        c->next_lo = st.interval.lo;
        c->next_hi = st.interval.hi;
        c->next_truth_in_interval = c->next_lo <= c->truth_value && c->truth_value <= c->next_hi;
      }
  } catch (const StopRequestedError&) {
    throw;  // not a failed run: nothing is journaled for it
  } catch (const std::exception& e) {
    c->next_error = e.what();
  }
}

}  // namespace

// Fills the case's findings from its diagnosis and judges it (both rules).
void JudgeSelftestCase(const DiagnosisSummary& ds, SelftestCase* c) {
  c->rmse_before_kpa = PooledRmse(ds.before);
  c->rmse_after_kpa = PooledRmse(ds.after);
  c->named = ds.verdict.empty() ? "" : ds.verdict.front().name;
  if (!ds.ranking.empty()) {
    c->top_ranked = ds.ranking.front().effect;
    c->top_statistic = ds.ranking.front().statistic;
    c->top_p = ds.ranking.front().p_value;
  }
  if (!c->named.empty()) {
    c->recovered = ds.verdict.front().values.begin()->second;
    for (const auto& st : ds.steps)
      if (st.kept && st.effect == c->named) {
        c->recovered_se = st.se;
        c->se_method = st.se_method;
        c->interval_lo = st.interval.lo;
        c->interval_hi = st.interval.hi;
        c->interval_words = DescribeInterval(st);
        c->truth_in_interval = st.interval.method == "profile" &&
                               st.interval.lo <= c->truth_value && c->truth_value <= st.interval.hi;
        break;
      }
  }
  c->named_right = c->named == c->concealed;
  c->rmse_halved = c->rmse_after_kpa <= 0.5 * c->rmse_before_kpa;
  c->recovered_ok = !c->concealed.empty() && c->named_right &&
                    std::fabs(c->recovered - c->truth_value) <= 0.25 * c->truth_value;
  c->passed = c->concealed.empty() ? c->named.empty()
                                   : (c->named_right && c->rmse_halved && c->recovered_ok);
  if (!c->concealed.empty()) {
    const DiagnosisSummary& own = ds.held_taken ? ds.held_pass.front() : ds;
    for (const DiagnosisSummary* pass : {&own, &ds})
      for (const RevealAdvice& r : pass->reveal) {
        if (r.effect != c->concealed || c->reported_unseen) continue;
        for (const auto& row : r.advice.rows)
          if (row.ok && row.detection_limit <= c->truth_value &&
              !(row.detection_limit >= c->reported_limit)) {
            c->reported_unseen = true;
            c->reported_test = row.test.words;
            c->reported_limit = row.detection_limit;
          }
      }
    // No further triaxial test shows it at this strength, but the diagnosis
    // said how to measure it outside the curves: reported unseen, with that.
    if (!c->reported_unseen)
      for (const DiagnosisSummary* pass : {&own, &ds})
        for (const RevealAdvice& r : pass->reveal)
          if (r.effect == c->concealed && !r.direct_measurement.empty() && !c->reported_unseen) {
            c->reported_unseen = true;
            c->reported_test = "measure it directly: " + r.direct_measurement;
          }
    if (!c->reported_unseen && c->advised &&
        (c->next_a == c->concealed || c->next_b == c->concealed) && c->next_expected_sd >= 2) {
      c->reported_unseen = true;
      c->reported_test = c->next_test;
    }
  }
  c->passed_issue30 = c->concealed.empty() ? c->named.empty()
                                           : (c->named_right && c->truth_in_interval) ||
                                                 (c->named.empty() && c->reported_unseen);
}

void JudgeDetectionLimit(const DiagnosisSummary& ds, double alpha, SelftestCase* c) {
  c->limit_checked = false;
  if (c->concealed.empty()) return;
  for (const CandidateScore& s : ds.ranking) {
    if (s.effect != c->concealed) continue;
    c->limit_checked = true;
    c->concealed_p = s.p_value;
    c->concealed_limit = s.detection_limit;
    c->concealed_detected = s.ok && s.admissible && s.above_chaos && s.p_value < alpha;
    c->limit_agrees = c->concealed_detected == (c->truth_value >= s.detection_limit);
    return;
  }
}

SelftestSummary RunDiagnosisSelftest(const SelftestOptions& o) {
  std::string err;
  if (!o.IsValid(&err)) throw std::invalid_argument("diagnose-selftest: " + err);
  const auto t0 = std::chrono::steady_clock::now();
  std::filesystem::create_directories(o.out_dir);
  std::vector<std::string> concealed;
  if (o.null_case) concealed.push_back("");
  for (const auto& e : EffectTable())
    if (o.effects.empty() ||
        std::find(o.effects.begin(), o.effects.end(), e.name) != o.effects.end())
      concealed.push_back(e.name);
  SelftestSummary s;
  for (const auto& name : concealed) {
    const auto tc = std::chrono::steady_clock::now();
    SelftestCase c;
    c.concealed = name;
    const std::string dir = o.out_dir + "/" + (name.empty() ? std::string("none") : name);
    std::filesystem::create_directories(dir);
    SyntheticLabOptions so;
    so.sigma3_kpa = o.sigma3_kpa;
    so.layers = o.layers;
    so.seeds = o.truth_seeds;
    so.scale = o.diagnosis.scale;
    so.strain = o.diagnosis.strain;
    so.inertial_number = o.diagnosis.inertial_number;
    so.points = o.points;
    so.noise_kpa = o.noise_kpa;
    so.volumetric = o.volumetric;
    so.noise_volumetric = o.noise_volumetric;
    so.noise_seed = 1 + s.cases.size();
    so.tensile = false;
    so.packing_clay = o.truth.clay;
    so.cache_dir = o.diagnosis.cache_dir;
    so.workers = o.diagnosis.workers;
    so.quiet = true;
    if (!name.empty()) {
      const EffectParameter& q = FindEffect(name)->parameters.front();
      c.parameter = q.name;
      c.truth_value = q.neutral + o.strength * q.typical;
      so.effects.push_back({name, {{q.name, c.truth_value}}});
    }
    if (!o.diagnosis.quiet)
      std::fprintf(stderr, "[%7.1f s] selftest: case %s\n", Since(t0),
                   name.empty() ? "(no effect)" : name.c_str());
    const SyntheticLab sl = MakeSyntheticLab(o.truth, so);
    {
      std::ofstream f(dir + "/lab.csv");
      f << sl.csv;
    }
    const LabData lab = ParseLabCsv(sl.csv, dir + "/lab.csv");
    const ModelParameters start =
        o.calibrate ? CalibrateWithout(lab, sl.csv, o, dir + "/calibrate") : o.truth;
    DiagnosisJobOptions d = o.diagnosis;
    d.out_dir = dir + "/diagnose";
    d.recording_replicates = static_cast<int>(o.truth_seeds.size());
    d.data_identity = sl.csv + "\n" + FormatParamsToml(start);
    const DiagnosisSummary ds = RunDiagnosis(lab, start, d);
    FollowAdvice(o, so, lab, start, d, ds, dir, &c);
    JudgeSelftestCase(ds, &c);
    JudgeDetectionLimit(ds, o.diagnosis.alpha, &c);
    c.dem_runs = ds.dem_runs;
    c.wall_time_s = Since(tc);
    s.passed += c.passed;
    s.passed_issue30 += c.passed_issue30;
    s.cases.push_back(c);
    s.wall_time_s = Since(t0);
    WriteReport(o, s);  // after every case: a partial self-test is visible
    if (!o.diagnosis.quiet)
      std::fprintf(stderr, "[%7.1f s] selftest: %s -> named %s, RMSE %.2f -> %.2f kPa%s\n",
                   Since(t0), name.empty() ? "(no effect)" : name.c_str(),
                   c.named.empty() ? "(nothing)" : c.named.c_str(), c.rmse_before_kpa,
                   c.rmse_after_kpa, c.passed ? ", pass" : ", FAIL");
  }
  return s;
}

}  // namespace demcal
