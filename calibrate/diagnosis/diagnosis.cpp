#include "diagnosis.h"

#include <fmt/format.h>

#include <chrono>

#include "calibrate/diagnosis/diagnosis_steps.h"

namespace demcal {

namespace {
std::string G(double v) { return fmt::format("{:.3g}", v); }
}  // namespace

DiagnosisSummary Diagnose(const LabData& lab, const ModelParameters& params,
                          const DiagnosisOptions& options, ModelEvaluator& model,
                          const DiagnosisLog& log) {
  return Diagnose(PrepareDiagnosis(lab, params, options), model, log);
}

DiagnosisSummary Diagnose(const DiagnosisProblem& problem, ModelEvaluator& model,
                          const DiagnosisLog& log) {
  const auto t0 = std::chrono::steady_clock::now();
  const DiagnosisOptions& options = problem.options;
  ResidualEvaluator evaluator(problem, model);
  DiagnosisSummary s;
  s.free = problem.free;
  for (const auto* c : problem.candidates) s.candidates.push_back(c->name);
  s.model_effects = problem.model_effects;
  s.params_before = problem.params;
  // 1. locate
  const LocateResult located = Locate(problem, evaluator, log);
  s.before = located.base.fits;
  s.windows = located.windows;
  s.residual_kpa = located.residual_kpa;
  s.noise_sd_kpa = located.noise_sd_kpa;
  s.bic_before = located.bic_before;
  // 2. name
  const Fingerprints fp = TakeFingerprints(problem, located, evaluator, log);
  s.chaos_rms_kpa = fp.chaos_rms_kpa;
  s.ranking = ScoreCandidates(problem, located, fp, located.base.r, {});
  if (!s.ranking.empty() && log) {
    const auto& b = s.ranking.front();
    log("name: best candidate " + b.effect + " (LM " + std::to_string(b.statistic) + ", p " +
        std::to_string(b.p_value) + ")");
  }
  // 3. model
  const ModelResult m = ModelMissing(problem, located, fp, s.ranking, evaluator, log);
  s.steps = m.steps;
  s.verdict = m.verdict;
  s.after = m.after;
  s.bic_after = m.bic_after;
  s.params_after = m.params_after;
  s.plain_words = PlainWords(s, options);
  const RunnerStats st = model.stats();
  s.dem_runs = st.dem_runs;
  s.journal_hits = st.journal_hits;
  s.imported_runs = st.imported_runs;
  s.evaluations = evaluator.evaluations();
  s.wall_time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return s;
}

std::string DescribeInterval(const ModelStep& st) {
  const std::string level = G(100 * st.interval_level) + "% interval";
  if (st.interval_method.rfind("none: ", 0) == 0)
    return "no " + level + ": " + st.interval_method.substr(6);
  if (st.interval_method != "profile") return "no " + level + ": " + st.interval_method;
  std::string t = level + " " + G(st.interval_lo) + " to " + G(st.interval_hi) + " " + st.unit +
                  " from the profile";
  if (st.interval_includes_neutral && st.interval_open_above)
    return t + ": every strength in its range fits, including none at all";
  if (st.interval_includes_neutral)
    t += ", which includes the neutral value: these recordings do not exclude its absence";
  else if (st.interval_open_above)
    t += ", open above: the curves hardly change over the top of its range, so these "
         "recordings do not bound it";
  return t;
}

std::string PlainWords(const DiagnosisSummary& summary, const DiagnosisOptions& options) {
  std::string t;
  const CandidateScore* top = summary.ranking.empty() ? nullptr : &summary.ranking.front();
  int located = 0;
  for (const auto& w : summary.windows) located += w.exceeds;
  t += std::to_string(located) + " of " + std::to_string(summary.windows.size()) +
       " test windows differ from the recordings by more than the noise. ";
  if (summary.verdict.empty()) {
    if (!top || !(top->admissible && top->p_value < options.alpha)) {
      t += "Nothing is missing beyond the noise: no candidate's score test is significant at "
           "alpha = " +
           G(options.alpha);
      if (top) t += " (the strongest, " + top->effect + ", has p = " + G(top->p_value) + ")";
      t += ".";
    } else if (!summary.steps.empty() && !summary.steps.front().disagreement.empty()) {
      const ModelStep& st = summary.steps.front();
      t += top->effect + " is significant by the score test (p = " + G(top->p_value) +
           ") and lowers BIC, but it is not kept: " + st.disagreement + ".";
    } else {
      t += top->effect + " is significant by the score test (p = " + G(top->p_value) +
           "), but refitting it does not lower BIC by " + G(options.min_bic_drop) +
           " or more below the start and the same refit without it, so no effect is kept: "
           "what the refit gains, the free parameters gain without it, or the mismatch is not "
           "one of the candidates' shapes.";
    }
    return t;
  }
  for (size_t k = 0; k < summary.steps.size(); ++k) {
    const ModelStep& st = summary.steps[k];
    if (!st.kept) continue;
    const CandidateScore* c = nullptr;
    for (const auto& r : summary.ranking)
      if (r.effect == st.effect) c = &r;
    const EffectDefinition* d = FindEffect(st.effect);
    t += (k == 0 ? "The physics most likely missing is " : "A second effect is also missing: ") +
         st.effect + " (" + d->description + "): " + st.parameter + " = " + G(st.value) + " " +
         st.unit + ", " + DescribeInterval(st) + ", lowers BIC from " + G(st.bic_before) + " to " +
         G(st.bic_after) + " and the mean RMSE / peak of the curves from " +
         G(100 * st.mean_rmse_relative_before) + "% to " + G(100 * st.mean_rmse_relative_after) +
         "%. ";
    if (!st.disagreement.empty()) t += "But " + st.disagreement + ". ";
    if (c && !c->explains.empty()) {
      t += "It explains ";
      for (size_t i = 0; i < c->explains.size() && i < 6; ++i)
        t += (i ? "; " : "") + c->explains[i];
      if (c->explains.size() > 6) t += "; and " + std::to_string(c->explains.size() - 6) + " more";
      t += ". ";
    }
  }
  return t;
}

}  // namespace demcal
