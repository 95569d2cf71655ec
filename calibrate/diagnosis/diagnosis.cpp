#include "diagnosis.h"

#include <fmt/format.h>

#include <chrono>

#include "calibrate/diagnosis/diagnosis_steps.h"
#include "calibrate/diagnosis/next_test.h"

namespace demcal {

DiagnosisSummary Diagnose(const LabData& lab, const ModelParameters& params,
                          const DiagnosisOptions& options, ModelEvaluator& model,
                          const DiagnosisLog& log) {
  return Diagnose(PrepareDiagnosis(lab, params, options), model, log);
}

namespace {

DiagnosisSummary DiagnoseOnce(const DiagnosisProblem& problem, ModelEvaluator& model,
                              const DiagnosisLog& log);

// The held pass: the implausible free parameters at their nearest
// plausible value, out of the free list; several candidates refitted (the
// held point is away from the calibrated optimum, where the score test's
// ranking misleads).
void HoldImplausible(const DiagnosisProblem& problem, ModelEvaluator& model,
                     const DiagnosisLog& log, DiagnosisSummary* s) {
  ParameterSpace held = problem.space;
  DiagnosisOptions o = problem.options;
  o.hold_implausible = false;
  o.intervals.clear();  // asked for at the calibrated point, not the held one
  o.refit_candidates = std::max(o.refit_candidates, 3);
  o.free = problem.free;
  for (const CompensationFlag& f : s->compensation) {
    CalibrationParameter* c = held.Find(f.parameter);
    if (!(c->plausible_upper > c->plausible_lower)) continue;
    const double v = std::clamp(c->value, c->plausible_lower, c->plausible_upper);
    if (v == c->value) continue;  // at a search bound only: no plausible value to hold
    c->value = v;
    c->pinned = false;
    s->held.emplace_back(f.parameter, v);
    o.free.erase(std::remove(o.free.begin(), o.free.end(), f.parameter), o.free.end());
  }
  if (s->held.empty()) return;
  ModelParameters p = ParamsFromSpace(held);
  p.effects = problem.params.effects;
  if (log) {
    std::string what;
    for (const auto& [name, v] : s->held) what += (what.empty() ? "" : ", ") + name + " = " + G(v);
    log("hold: a free parameter is implausible; diagnosing again with " + what +
        " (plausible), out of the free parameters");
  }
  s->held_pass.push_back(DiagnoseOnce(PrepareDiagnosis(*problem.lab, p, o), model, log));
  const DiagnosisSummary& h = s->held_pass.front();
  s->held_taken = TakeHeldPass(*s, h, o.min_bic_drop);
  if (s->held_taken) {  // the steps stay the calibrated point's; held_pass has its own
    s->verdict_at_calibrated = s->verdict;
    s->verdict = h.verdict;
    s->after = h.after;
    s->bic_after = h.bic_after;
    s->params_after = h.params_after;
  }
}

}  // namespace

bool TakeHeldPass(const DiagnosisSummary& at_calibrated, const DiagnosisSummary& held,
                  double min_bic_drop) {
  // Against the calibrated point's own result (its start when it found
  // nothing): an effect with plausible parameters is preferred unless it
  // fits clearly worse.
  if (!held.verdict.empty()) return held.bic_after <= at_calibrated.bic_after + min_bic_drop;
  // No effect with plausible parameters, against an effect the calibrated
  // point asks for: the simpler, plausible model is taken when it fits at
  // least as well — the effect then explains what the implausible value
  // leaves, not missing physics (DEM user workflow, rolling resistance
  // concealed: friction 1.35 plus a pore pressure BIC 17.5, friction 1.0
  // and no effect 17.3).
  return !at_calibrated.verdict.empty() && held.bic_after <= at_calibrated.bic_after;
}

DiagnosisSummary Diagnose(const DiagnosisProblem& problem, ModelEvaluator& model,
                          const DiagnosisLog& log) {
  const auto t0 = std::chrono::steady_clock::now();
  DiagnosisSummary s = DiagnoseOnce(problem, model, log);
  // Also when something was found: an implausible parameter may have taken
  // the effect's place and left a residual another candidate fits
  // (docs/diagnosis.md, "Held at a plausible value").
  if (problem.options.hold_implausible && !s.compensation.empty())
    HoldImplausible(problem, model, log, &s);
  s.plain_words = PlainWords(s, problem.options);
  const RunnerStats st = model.stats();
  s.dem_runs = st.dem_runs;
  s.journal_hits = st.journal_hits;
  s.imported_runs = st.imported_runs;
  s.wall_time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return s;
}

namespace {

DiagnosisSummary DiagnoseOnce(const DiagnosisProblem& problem, ModelEvaluator& model,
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
  LocateResult located = Locate(problem, evaluator, log);
  s.before = located.base.fits;
  s.residual_kpa = located.residual_kpa;
  s.noise_sd_kpa = located.noise_sd_kpa;
  s.bic_before = located.bic_before;
  // 2. name
  const Fingerprints fp = TakeFingerprints(problem, located, evaluator, log);
  if (problem.cross_validated()) {  // located again on what the fit did not see
    LocateHeldOut(problem, fp.free_jacobian, &located);
    DescribeHoldOut(problem, &s.fitted_recordings, &s.held_out_recordings);
    if (log) {
      int n = 0, of = 0;
      for (const auto& w : located.windows) {
        of += w.held_out;
        n += w.held_out && w.exceeds;
      }
      log("locate: cross-validated; " + std::to_string(n) + " of " + std::to_string(of) +
          " held-out windows differ from the fit to the others' prediction by more than the "
          "noise");
    }
  }
  s.windows = located.windows;
  s.chaos_rms_kpa = fp.chaos_rms_kpa;
  s.ranking = ScoreCandidates(problem, located, fp, located.base.r, {});
  {
    ParameterSpace calibrated = problem.space;
    calibrated.SetFree(problem.free);
    s.compensation = CompensationFlags(calibrated);
    for (const auto& c : s.ranking)
      if (!c.identifiable && c.fingerprint_rms_kpa > 0) s.mimicked.push_back(c.effect);
  }
  if (!s.ranking.empty() && log) {
    const auto& b = s.ranking.front();
    log("name: best candidate " + b.effect + " (LM " + std::to_string(b.statistic) + ", p " +
        std::to_string(b.p_value) + ")");
  }
  if (!options.intervals.empty()) s.intervals = IntervalsAt(problem, located, fp, evaluator, log);
  // 3. model
  const ModelResult m =
      ModelMissing(problem, located, fp, s.ranking, evaluator, log, !s.compensation.empty());
  s.steps = m.steps;
  s.verdict = m.verdict;
  s.after = m.after;
  s.bic_after = m.bic_after;
  s.params_after = m.params_after;
  s.unconverged = m.unconverged;
  // 4. the next test, when the top two explanations are not separated
  if (!options.next_tests.empty()) {
    Explanation a, b;
    std::string why;
    if (ConfusablePair(s.steps, options.min_bic_drop, &a, &b, &why))
      s.next_test.push_back(RecommendNextTest(problem, located, fp, a, b, why, model, log));
    // 5. what these recordings cannot see, and what would show it
    if (options.reveal_candidates > 0)
      s.reveal = RevealUnseen(problem, located, fp, s.ranking, s.steps, model, log);
  }
  s.plain_words = PlainWords(s, options);
  const RunnerStats st = model.stats();
  s.dem_runs = st.dem_runs;
  s.journal_hits = st.journal_hits;
  s.imported_runs = st.imported_runs;
  s.evaluations = evaluator.evaluations();
  s.wall_time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return s;
}

}  // namespace

std::string DescribeInterval(const ProfiledInterval& v, const std::string& unit, bool effect) {
  const std::string level = G(100 * v.level) + "% interval";
  if (v.method.rfind("none: ", 0) == 0) return "no " + level + ": " + v.method.substr(6);
  if (v.method != "profile") return "no " + level + ": " + v.method;
  std::string t = level + " " + G(v.lo) + " to " + G(v.hi) + Unit(unit) + " from the profile";
  if (v.between_runs)
    t += " (no run of the profile in it fits: the score changes sign between the runs at " +
         G(v.lo) + " and " + G(v.hi) + Unit(unit) +
         ", both rejected, so the values that fit lie between them; runs in between, e.g. "
         "more --profile-points, would narrow it)";
  if (v.regions.size() > 1) {
    t += " (the profile is not monotone: the strengths in";
    for (size_t i = 0; i < v.regions.size(); ++i)
      t += std::string(i == 0                      ? " "
                       : i + 1 == v.regions.size() ? " and "
                                                   : ", ") +
           G(v.regions[i].first) + " to " + G(v.regions[i].second) + Unit(unit);
    t += " fit, those between them do not; the interval is their hull, since these recordings "
         "exclude none of them)";
  }
  if (v.unsettled_below || v.unsettled_above) {
    // Widened where the others' refits did not settle (model_step.cpp).
    t += std::string(" (the profile's own ") + G(v.settled_lo) + " to " + G(v.settled_hi) +
         ", widened to the range's end " + (v.unsettled_above ? "above" : "below") +
         (v.unsettled_below && v.unsettled_above ? " and below" : "") +
         ": the other free parameters were still moving to fit the strengths beyond it when "
         "the profile's refits ran out (--profile-refits), so they are not shown to be "
         "excluded)";
  }
  if (v.open_below && v.open_above)
    return t + (effect ? ": every strength in its range fits, including none at all"
                       : ": every value in its range fits");
  if (v.open_below)
    t += effect ? ", which includes the neutral value: these recordings do not exclude its absence"
                : ", open below: these recordings do not bound it below its range's end";
  else if (v.open_above)
    t += v.hi > v.searched_hi && v.searched_hi > v.lo
             ? ", open above: the curves hardly change over the top of the profiled range (to " +
                   G(v.searched_hi) + Unit(unit) +
                   "), so these recordings do not bound it; the strengths above, up to its bound " +
                   G(v.hi) + Unit(unit) + ", were not run, so they are not excluded"
             : std::string(
                   ", open above: the curves hardly change over the top of its range, "
                   "so these recordings do not bound it");
  return t;
}

std::string DescribeInterval(const ModelStep& st) {
  return DescribeInterval(st.interval, st.unit, true);
}

namespace {

// What the calibration may have absorbed, in words (empty when nothing).
std::string CompensationWords(const DiagnosisSummary& s) {
  std::string t;
  auto list = [](const std::vector<std::string>& v) {
    std::string out;
    for (size_t i = 0; i < v.size(); ++i)
      out += (i == 0 ? "" : i + 1 == v.size() ? " and " : ", ") + v[i];
    return out;
  };
  if (!s.compensation.empty()) {
    t += "The calibration left ";
    for (size_t i = 0; i < s.compensation.size(); ++i) {
      const CompensationFlag& c = s.compensation[i];
      t += (i == 0 ? "" : "; ") + c.parameter + " = " + G(c.value) + ", " + c.reason;
    }
    t += ". A free parameter pressed against a limit often stands in for physics the model "
         "leaves out. ";
  }
  if (!s.mimicked.empty()) {
    t += "On these recordings the free parameters can mimic " + list(s.mimicked) +
         ", so the diagnosis cannot tell " + (s.mimicked.size() == 1 ? "it" : "them") +
         " from a change of those parameters";
    if (!s.compensation.empty() && s.held.empty())
      t += ": to test " + std::string(s.mimicked.size() == 1 ? "it" : "them") +
           ", hold the flagged parameter at a plausible value (in --params, and out of --free) "
           "or record what the free parameters cannot mimic (the volume change, another "
           "sigma3, reinforced tests)";
    t += ".";
  }
  return t;
}

}  // namespace

std::string PlainWords(const DiagnosisSummary& summary, const DiagnosisOptions& options) {
  // The calibrated point's own final BIC (its start when it kept nothing).
  auto at_calibrated_bic = [](const DiagnosisSummary& s) {
    double b = s.bic_before;
    for (const auto& st : s.steps)
      if (st.kept) b = st.bic_after;
    return b;
  };
  auto add = [](std::string* t, const std::string& more) {
    if (!more.empty()) *t += (t->empty() || t->back() == ' ' ? "" : " ") + more;
  };
  std::string t;
  if (summary.held_taken) {  // the calibrated point's own words, then the held pass's
    DiagnosisSummary at_calibrated = summary;
    at_calibrated.verdict = summary.verdict_at_calibrated;
    at_calibrated.held_pass.clear();
    t = "At the calibrated point: " + VerdictWords(at_calibrated, options);
  } else {
    t = VerdictWords(summary, options);
  }
  add(&t, CompensationWords(summary));
  if (!summary.held_pass.empty()) {
    const DiagnosisSummary& h = summary.held_pass.front();
    std::string what;
    for (const auto& [name, v] : summary.held)
      what += (what.empty() ? "" : ", ") + name + " at " + G(v);
    add(&t, "Diagnosed again with " + what +
                " (plausible, held out of the free parameters): " + VerdictWords(h, options));
    if (summary.held_taken && h.verdict.empty()) {
      std::string named;
      for (const auto& e : summary.verdict_at_calibrated)
        named += (named.empty() ? "" : " and ") + e.name;
      add(&t,
          "This is the verdict: with the held value the model fits as well without any "
          "effect as the calibrated point does with " +
              named + " (BIC " + G(h.bic_after) + " against " + G(at_calibrated_bic(summary)) +
              "): what " + named +
              " explains there is what the implausible value leaves, not missing physics.");
    } else if (summary.held_taken) {
      add(&t,
          "This is the verdict: with the held value the model fits as well as from the "
          "calibrated point or better (BIC " +
              G(h.bic_after) + " against " + G(at_calibrated_bic(summary)) +
              "), with physics instead of an implausible parameter.");
    } else if (!h.verdict.empty())
      add(&t, "Not taken: its BIC " + G(h.bic_after) + " is worse than the calibrated point's " +
                  G(summary.bic_after) + " by more than " + G(options.min_bic_drop) + ".");
  }
  // The next test for the verdict's own pass.
  const DiagnosisSummary& own = summary.held_taken ? summary.held_pass.front() : summary;
  if (!own.next_test.empty()) add(&t, NextTestWords(own.next_test.front()));
  for (const RevealAdvice& r : own.reveal) add(&t, RevealWords(r));
  return t;
}

std::string VerdictWords(const DiagnosisSummary& summary, const DiagnosisOptions& options) {
  std::string t;
  const CandidateScore* top = summary.ranking.empty() ? nullptr : &summary.ranking.front();
  if (!summary.held_out_recordings.empty()) {
    int located = 0, held = 0;
    for (const auto& w : summary.windows) {
      held += w.held_out;
      located += w.held_out && w.exceeds;
    }
    auto list = [](const std::vector<std::string>& v) {
      std::string out;
      for (const auto& x : v) out += (out.empty() ? "" : "; ") + x;
      return out;
    };
    t += "Cross-validated: the free parameters fitted to " + list(summary.fitted_recordings) +
         "; located and tested on what that fit predicts for " + list(summary.held_out_recordings) +
         " (held out). " + std::to_string(located) + " of " + std::to_string(held) +
         " held-out windows differ from the prediction by more than the noise. ";
  } else {
    int located = 0;
    for (const auto& w : summary.windows) located += w.exceeds;
    t += std::to_string(located) + " of " + std::to_string(summary.windows.size()) +
         " test windows differ from the recordings by more than the noise. ";
  }
  if (summary.verdict.empty()) {
    std::string top_effect = top ? top->effect : "";
    double top_p = top ? top->p_value : 1;
    if (summary.unconverged.found) {
      const UnconvergedCalibration& u = summary.unconverged;
      t += "The calibrated point is not its free parameters' optimum: refitted without any "
           "further effect they lower BIC from " +
           G(u.bic_before) + " to " + G(u.bic_after) + " (params_after.toml is that refit). ";
      top_effect = u.strongest;
      top_p = u.strongest_p;
    }
    if (options.max_effects == 0) {
      // Locate and name only: a score test that is not significant clears
      // nothing when the model step that would check it was not run.
      t += "Located and named only (no model step: max_effects = 0)";
      if (top)
        t += ": the strongest candidate, " + top->effect + ", has p = " + G(top->p_value) +
             (top->admissible && top->p_value < options.alpha
                  ? ", significant at alpha = " + G(options.alpha)
                  : ", not significant at alpha = " + G(options.alpha));
      t += ". Whether physics is missing is not concluded here; the detection limits say what "
           "these recordings can reveal.";
    } else if (summary.unconverged.found && summary.steps.empty()) {
      t += "There no candidate's score test is significant at alpha = " + G(options.alpha);
      if (!top_effect.empty())
        t += " (the strongest, " + top_effect + ", has p = " + G(top_p) + ")";
      t += ": the mismatch was the calibration's, not missing physics.";
    } else if ((!top || !(top->admissible && top->p_value < options.alpha)) &&
               !summary.steps.empty()) {
      // Refitted although none was significant: the calibration left a free
      // parameter at a bound or implausible, which is itself a clue, so the
      // words must not read as a clean bill.
      const ModelStep& st = summary.steps.front();
      std::string tried = st.effect;
      for (const auto& a : st.alternatives) tried += ", " + a.effect;
      t += "No candidate's score test is significant at alpha = " + G(options.alpha);
      if (!top_effect.empty())
        t += " (the strongest, " + top_effect + ", has p = " + G(top_p) + ")";
      t += "; refitted all the same, because the calibration left parameters at a bound or "
           "implausible: " +
           (st.disagreement.empty()
                ? tried + " do not lower BIC by " + G(options.min_bic_drop) +
                      " or more below the same refit without them"
                : tried + ", of which " + st.effect + " is not kept: " + st.disagreement) +
           ". Nothing is found beyond the noise, which here does not clear the model: what the "
           "free parameters stand in for may be what these recordings cannot see.";
    } else if (!top || !(top->admissible && top->p_value < options.alpha)) {
      t += "Nothing is missing beyond the noise: no candidate's score test is significant at "
           "alpha = " +
           G(options.alpha);
      if (!top_effect.empty())
        t += " (the strongest, " + top_effect + ", has p = " + G(top_p) + ")";
      t += ".";
    } else if (summary.steps.empty()) {
      t += top->effect +
           " is significant by the score test at the calibrated point (p = " + G(top->p_value) +
           "), but no candidate is where the free parameters alone end: their nonlinear "
           "response read as it. Nothing is missing beyond the noise.";
    } else if (!summary.steps.empty() && !summary.steps.front().disagreement.empty()) {
      const ModelStep& st = summary.steps.front();
      t += st.effect + " is significant by the score test and lowers BIC, but it is not kept: " +
           st.disagreement + ".";
    } else {
      t += summary.steps.front().effect +
           " is significant by the score test, but refitting it does not lower BIC by " +
           G(options.min_bic_drop) +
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
         st.effect + " (" + d->description + "): " + st.parameter + " = " + G(st.value) +
         Unit(st.unit) + ", " + DescribeInterval(st) + ", lowers BIC from " + G(st.bic_before) +
         " to " + G(st.bic_after) + " and the mean RMSE / peak of the curves from " +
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
