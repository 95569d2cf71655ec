#include "calibrate/diagnosis/next_test.h"

#include <fmt/format.h>
#include <gsl/gsl_cdf.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <random>

#include "calibrate/diagnosis/diagnosis_steps.h"
#include "calibrate/model_evaluator.h"
#include "objectives/number_text.h"

namespace demcal {

namespace {

std::string TestWords(double s3, int layers) {
  return ExactNumber(s3) + " kPa" +
         (layers > 0 ? " with " + std::to_string(layers) + " layer" + (layers > 1 ? "s" : "") : "");
}

std::string ListWords(const std::vector<std::string>& v) {
  std::string out;
  for (size_t i = 0; i < v.size(); ++i)
    out += (i == 0 ? "" : i + 1 == v.size() ? " and " : ", ") + v[i];
  return out;
}

std::string ExplanationWords(const std::string& effect) {
  return effect.empty() ? "the free parameters alone (no effect)" : effect;
}

// Relative white scatter (s.d. over the largest |value|) of the recorded
// channel, the median over the tests that have it; 0 when none does.
double RelativeWhiteScatter(const LabData& lab, bool volumetric) {
  std::vector<double> rel;
  for (const auto& t : lab.tests) {
    const std::vector<double>& y = volumetric ? t.volumetric_strain : t.deviator_stress_kpa;
    if (y.size() < 5) continue;
    double top = 0;
    for (double v : y) top = std::max(top, std::fabs(v));
    if (top > 0) rel.push_back(std::sqrt(WhiteVariance(y)) / top);
  }
  if (rel.empty()) return 0;
  std::nth_element(rel.begin(), rel.begin() + rel.size() / 2, rel.end());
  return rel[rel.size() / 2];
}

}  // namespace

const std::vector<std::string>& NextTestKinds() {
  static const std::vector<std::string> k = {"volume_change", "sigma3", "reinforced"};
  return k;
}

std::vector<NextTestOption> NextTestMenu(const LabData& lab, const DiagnosisOptions& o,
                                         std::vector<std::string>* not_offered) {
  std::vector<NextTestOption> menu;
  auto asked = [&](const std::string& k) {
    return std::find(o.next_tests.begin(), o.next_tests.end(), k) != o.next_tests.end();
  };
  auto refuse = [&](const std::string& m) {
    if (not_offered) not_offered->push_back(m);
  };
  if (lab.tests.empty()) return menu;
  std::vector<double> s3;
  bool any_ev = false, all_ev = true, reinforced = false, plain = false;
  for (const auto& t : lab.tests) {
    s3.push_back(t.sigma3_kpa);
    const bool ev = !t.volumetric_strain.empty();
    any_ev = any_ev || ev;
    all_ev = all_ev && ev;
    reinforced = reinforced || t.layers > 0;
    plain = plain || t.layers == 0;
  }
  std::sort(s3.begin(), s3.end());
  s3.erase(std::unique(s3.begin(), s3.end()), s3.end());
  const double mid = s3[s3.size() / 2];
  // New tests are recorded as these are: the volume change too when any
  // recorded test has it.
  const bool new_ev = any_ev && o.use_volumetric;
  const int layers = plain ? 0 : lab.tests.front().layers;
  if (asked("volume_change")) {
    if (!o.use_volumetric) {
      refuse("volume_change: the diagnosis compares q only (use_volumetric is off)");
    } else if (all_ev) {
      refuse("volume_change: every recorded test has its volume change");
    } else {
      NextTestOption v;
      v.kind = "volume_change";
      v.q = false;
      v.volumetric = true;
      std::vector<std::string> names;
      for (const auto& t : lab.tests)
        if (t.volumetric_strain.empty()) {
          v.tests.emplace_back(t.sigma3_kpa, t.layers);
          names.push_back(TestWords(t.sigma3_kpa, t.layers));
        }
      v.words = "record the volume change of the tests at " + ListWords(names);
      menu.push_back(v);
    }
  }
  // A fifth of the lowest sigma3 too: what acts at the boundary whatever
  // the confinement (a membrane's hoop restraint, a meniscus' suction) is a
  // larger share of q there, while the packing's scatter shrinks with the
  // confinement.
  if (asked("sigma3"))
    for (double s : {s3.front() / 5, s3.front() / 2, 2 * s3.back()}) {
      NextTestOption v;
      v.kind = "sigma3";
      v.volumetric = new_ev;
      v.tests = {{s, layers}};
      v.words = "run a test at sigma3 = " + TestWords(s, layers) +
                (new_ev ? ", recording q and the volume change" : ", recording q");
      menu.push_back(v);
    }
  if (asked("reinforced")) {
    if (reinforced) {
      refuse("reinforced: reinforced tests are recorded");
    } else {
      NextTestOption v;
      v.kind = "reinforced";
      v.volumetric = new_ev;
      v.tests = {{mid, 3}};
      v.words = "run a test with 3 geogrid layers at sigma3 = " + ExactNumber(mid) + " kPa";
      menu.push_back(v);
    }
  }
  refuse(
      "strain_rate: the recordings' format holds one test per sigma3 and layer count, so a "
      "second rate of the same test could not be diagnosed with the others");
  refuse("unload_reload: the DEM protocol loads monotonically (no unload-reload stage)");
  refuse(
      "drained: the model's drainage is a candidate effect (undrained_pore_pressure), not a "
      "test condition it can change");
  return menu;
}

bool ConfusablePair(const std::vector<ModelStep>& steps, double min_bic_drop, Explanation* a,
                    Explanation* b, std::string* why) {
  if (steps.empty()) return false;
  const ModelStep& st = steps.back();
  // A refit that ended at the effect's neutral value is the null model with
  // one more parameter, not an explanation: two of them "tie" at the null
  // refit's BIC plus its penalty, and their simulated difference is zero
  // (DEM user workflow, rolling_volume: membrane and suction both refitted
  // to 0, "separation 0 noise s.d."). What would show such an effect is
  // RevealUnseen's to say.
  auto at_neutral = [](const std::string& effect, double value) {
    const EffectDefinition* d = FindEffect(effect);
    return d && value <= d->parameters.front().neutral;
  };
  if (at_neutral(st.effect, st.value)) return false;
  const ModelStep::Alternative* alt = nullptr;
  for (const auto& x : st.alternatives)
    if (!at_neutral(x.effect, x.value) && (!alt || x.bic_after < alt->bic_after)) alt = &x;
  *a = {st.effect, st.point, st.bic_after};
  if (alt && alt->bic_after - st.bic_after < min_bic_drop) {
    *b = {alt->effect, alt->point, alt->bic_after};
    *why = "their refits' BIC differ by " + G(alt->bic_after - st.bic_after) + " (" +
           G(st.bic_after) + " and " + G(alt->bic_after) + "), less than " + G(min_bic_drop);
    return true;
  }
  if (st.null_point.parameters().empty()) return false;  // no null refit
  *b = {"", st.null_point, st.bic_null};
  if (st.interval.open_below) {
    *why = "the interval of " + st.parameter + " includes its neutral value";
    return true;
  }
  if (st.bic_after > st.bic_null - min_bic_drop) {
    *why = "its refit's BIC " + G(st.bic_after) + " does not beat the same refit without it (" +
           G(st.bic_null) + ") by " + G(min_bic_drop);
    return true;
  }
  return false;
}

NextTestAdvice RecommendNextTest(const DiagnosisProblem& problem, const LocateResult& located,
                                 const Fingerprints& fp, const Explanation& a, const Explanation& b,
                                 const std::string& why, ModelEvaluator& model,
                                 const DiagnosisLog& log,
                                 const std::vector<double>* present_difference) {
  const DiagnosisOptions& o = problem.options;
  NextTestAdvice adv;
  adv.a = a.effect;
  adv.b = b.effect;
  adv.bic_a = a.bic;
  adv.bic_b = b.bic;
  adv.why = why;
  const std::vector<NextTestOption> menu = NextTestMenu(*problem.lab, o, &adv.not_offered);
  if (menu.empty()) return adv;
  auto say = [&](const std::string& m) {
    if (log) log(m);
  };
  say("next test: " + ExplanationWords(a.effect) + " and " + ExplanationWords(b.effect) +
      " are not separated (" + why + "); simulating " + std::to_string(menu.size()) +
      " further tests at both");
  const size_t n = menu.size(), np = o.packing_seeds.size();
  // Each option's tests as recordings: the model at explanation a, as the
  // lab would record it if a were true (with the recordings' own white
  // scatter, so the noise model sees it), then the problem on them.
  std::vector<LabData> labs(n);

  for (size_t i = 0; i < n; ++i) {
    labs[i].source = "next test (" + menu[i].kind + ")";
    for (const auto& [s3, layers] : menu[i].tests) {
      TriaxialRecord t;
      t.sigma3_kpa = s3;
      t.layers = layers;
      t.source = labs[i].source;
      labs[i].tests.push_back(t);
    }
  }
  std::vector<DemRequest> rq;
  std::vector<size_t> first;
  auto add = [&](size_t i, const ParameterSpace& pt, const std::vector<uint64_t>& seeds) {
    first.push_back(rq.size());
    for (auto& r :
         TestRequests(labs[i], seeds, ParamsFromSpace(pt), EffectsFromSpace(pt), problem.settings))
      rq.push_back(r);
  };
  for (size_t i = 0; i < n; ++i) add(i, a.point, o.packing_seeds);
  first.push_back(rq.size());
  const std::vector<size_t> first_a = first;
  const std::vector<DemResult> runs_a = model.Run(rq);
  adv.rows.resize(n);
  const double white_q = RelativeWhiteScatter(*problem.lab, false),
               white_ev = RelativeWhiteScatter(*problem.lab, true);
  std::mt19937 rng(20261220);
  std::normal_distribution<double> unit_noise(0, 1);
  for (size_t i = 0; i < n; ++i) {
    NextTestRow& row = adv.rows[i];
    row.test = menu[i];
    const std::vector<DemResult> mine(runs_a.begin() + first_a[i], runs_a.begin() + first_a[i + 1]);
    row.error = FirstRunError(mine.begin(), mine.end());
    if (!row.error.empty()) continue;
    const std::vector<SimulatedCurve> c = MeanCurves(labs[i], mine, np);
    for (size_t t = 0; t < c.size(); ++t) {
      TriaxialRecord& rec = labs[i].tests[t];
      const SimulatedCurve& s = c[t];
      double top_q = 0, top_ev = 0;
      for (double v : s.deviator_stress_kpa) top_q = std::max(top_q, std::fabs(v));
      for (double v : s.volumetric_strain) top_ev = std::max(top_ev, std::fabs(v));
      for (size_t k = 0; k < s.axial_strain.size(); ++k) {
        rec.axial_strain.push_back(s.axial_strain[k]);
        rec.deviator_stress_kpa.push_back(s.deviator_stress_kpa[k] +
                                          white_q * top_q * unit_noise(rng));
        if (menu[i].volumetric && k < s.volumetric_strain.size())
          rec.volumetric_strain.push_back(s.volumetric_strain[k] +
                                          white_ev * top_ev * unit_noise(rng));
      }
      if (menu[i].volumetric && rec.volumetric_strain.size() != rec.axial_strain.size())
        row.error = "the model's runs have no volumetric strain";
    }
  }
  // The problem on each option's tests, and its runs in one batch: b and
  // the calibrated point on the packing seeds, the calibrated point on the
  // noise seeds, and a step of each free parameter on the fingerprint seed
  // (as TakeFingerprints takes them: on the recorded tests these are the
  // journal's runs).
  std::vector<DiagnosisProblem> pp(n, problem);
  std::vector<double> h;
  const std::vector<ParameterSpace> steps = FreeSteps(problem, &h);
  rq.clear();
  first.clear();
  std::vector<size_t> item_first(n + 1, 0);
  for (size_t i = 0; i < n; ++i) {
    DiagnosisProblem& p = pp[i];
    p.lab = &labs[i];
    p.volumetric_tests.clear();
    if (menu[i].volumetric)
      for (size_t t = 0; t < labs[i].tests.size(); ++t) p.volumetric_tests.push_back(t);
    p.screen_lab = {};
    p.screen_tests.clear();
    item_first[i] = first.size();
    if (!adv.rows[i].error.empty()) continue;
    add(i, b.point, o.packing_seeds);
    add(i, problem.space, o.packing_seeds);
    for (uint64_t s : o.noise_seeds) add(i, problem.space, {s});
    for (const auto& p : steps) add(i, p, {o.noise_seeds.front()});
  }
  item_first[n] = first.size();
  first.push_back(rq.size());
  say("next test: " + std::to_string(rq.size()) + " runs (one batch)");
  const std::vector<DemResult> runs = model.Run(rq);
  adv.runs = static_cast<int>(runs_a.size() + runs.size());
  // The present windows' free-parameter Jacobian, in window-mean noise s.d.
  const std::vector<double> sd_old = located.noise.CellNoise();
  Eigen::MatrixXd j_old(static_cast<Eigen::Index>(sd_old.size()), fp.free_jacobian.cols());
  for (Eigen::Index j = 0; j < fp.free_jacobian.cols(); ++j) {
    const std::vector<double> m = located.noise.CellMeans(fp.free_jacobian.col(j));
    for (size_t c = 0; c < m.size(); ++c)
      j_old(static_cast<Eigen::Index>(c), j) = sd_old[c] > 0 ? m[c] / sd_old[c] : 0.0;
  }
  for (size_t i = 0; i < n; ++i) {
    NextTestRow& row = adv.rows[i];
    if (!row.error.empty()) {
      row.ok = false;
      continue;
    }
    auto point = [&](size_t k, const LabData& on, size_t seeds) {
      const size_t f = item_first[i] + k;
      return ResidualsOf(
          pp[i], on, std::vector<DemResult>(runs.begin() + first[f], runs.begin() + first[f + 1]),
          seeds);
    };
    const Evaluated ea = ResidualsOf(
        pp[i], labs[i],
        std::vector<DemResult>(runs_a.begin() + first_a[i], runs_a.begin() + first_a[i + 1]), np);
    const Evaluated eb = point(0, labs[i], np), ec = point(1, labs[i], np);
    std::vector<Evaluated> noise, stepped;
    for (size_t s = 0; s < o.noise_seeds.size(); ++s) noise.push_back(point(2 + s, labs[i], 1));
    for (size_t j = 0; j < steps.size(); ++j)
      stepped.push_back(point(2 + o.noise_seeds.size() + j, labs[i], 1));
    std::string err = !ea.ok ? ea.error : !eb.ok ? eb.error : !ec.ok ? ec.error : "";
    for (const auto& e : noise)
      if (err.empty() && !e.ok) err = e.error;
    for (const auto& e : stepped)
      if (err.empty() && !e.ok) err = e.error;
    if (!err.empty()) {
      row.ok = false;
      row.error = err;
      continue;
    }
    std::vector<Eigen::VectorXd> reruns;
    for (const auto& e : noise) reruns.push_back(e.r);
    const NoiseModel nm = MeasureNoise(pp[i], ec, reruns, nullptr);
    const std::vector<double> sd = nm.CellNoise();
    std::vector<size_t> cells;
    for (size_t c = 0; c < nm.cells.size(); ++c)
      if ((nm.cells[c].volumetric ? menu[i].volumetric : menu[i].q) && sd[c] > 0)
        cells.push_back(c);
    const std::vector<double> d = nm.CellMeans(eb.r - ea.r);
    const auto m = static_cast<Eigen::Index>(cells.size()), k = j_old.cols();
    Eigen::VectorXd z(m);
    Eigen::MatrixXd j_new(m, k);
    for (Eigen::Index c = 0; c < m; ++c) z[c] = d[cells[c]] / sd[cells[c]];
    for (Eigen::Index j = 0; j < k; ++j) {
      const std::vector<double> col =
          nm.CellMeans((stepped[j].r - noise.front().r) / h[static_cast<size_t>(j)]);
      for (Eigen::Index c = 0; c < m; ++c) j_new(c, j) = col[cells[c]] / sd[cells[c]];
    }
    // min over a move x of the free parameters of |J_old x|^2 + |z + J_new x|^2:
    // what of the difference they cannot take up without spoiling the
    // present windows.
    Eigen::MatrixXd jj(j_old.rows() + m, k);
    jj << j_old, j_new;
    Eigen::VectorXd rhs = Eigen::VectorXd::Zero(j_old.rows() + m);
    if (present_difference)
      for (Eigen::Index c = 0; c < j_old.rows(); ++c) rhs[c] = present_difference->at(c);
    rhs.tail(m) = z;
    const Eigen::VectorXd x = jj.completeOrthogonalDecomposition().solve(-rhs);
    row.windows = static_cast<int>(m);
    row.separation_before_refit = z.norm();
    row.separation = (rhs + jj * x).norm();
    row.runs =
        static_cast<int>(labs[i].tests.size() * (3 * np + o.noise_seeds.size() + steps.size()));
  }
  std::stable_sort(adv.rows.begin(), adv.rows.end(),
                   [](const NextTestRow& x, const NextTestRow& y) {
                     if (x.ok != y.ok) return x.ok;
                     return x.separation > y.separation;
                   });
  if (!adv.rows.empty() && adv.rows.front().ok)
    say("next test: best " + adv.rows.front().test.words + " (separation " +
        G(adv.rows.front().separation) + " noise s.d.)");
  return adv;
}

std::vector<RevealAdvice> RevealUnseen(const DiagnosisProblem& problem, const LocateResult& located,
                                       const Fingerprints& fp,
                                       const std::vector<CandidateScore>& ranking,
                                       const std::vector<ModelStep>& steps, ModelEvaluator& model,
                                       const DiagnosisLog& log) {
  const DiagnosisOptions& o = problem.options;
  auto typical = [&](const CandidateScore& c) {
    const EffectParameter& q = FindEffect(c.effect)->parameters.front();
    return q.neutral + q.typical;
  };
  // Refitted, not kept, its absence not excluded: the step's words.
  std::map<std::string, std::string> unresolved;
  for (const ModelStep& st : steps)
    if (!st.kept && st.interval.method == "profile" && st.interval.open_below &&
        !unresolved.count(st.effect))
      unresolved[st.effect] = "refitted, not kept: its " + DescribeInterval(st);
  // Not observable at all, or a typical strength under the detection limit.
  std::vector<const CandidateScore*> unseen;
  for (const auto& c : ranking)
    if (c.ok && c.fingerprint_method != "prescreened" && c.fingerprint_rms_kpa > 0 &&
        (unresolved.count(c.effect) || !c.observable || !(c.detection_limit <= typical(c))))
      unseen.push_back(&c);
  // The unresolved first, then the largest responses: the likeliest to
  // show elsewhere.
  std::stable_sort(unseen.begin(), unseen.end(), [&](const auto* x, const auto* y) {
    const bool ux = unresolved.count(x->effect) > 0, uy = unresolved.count(y->effect) > 0;
    if (ux != uy) return ux;
    return x->fingerprint_rms_kpa > y->fingerprint_rms_kpa;
  });
  if (unseen.size() > static_cast<size_t>(o.reveal_candidates))
    unseen.resize(static_cast<size_t>(o.reveal_candidates));
  const std::vector<double> sd_old = located.noise.CellNoise();
  // The strength a score test detects at alpha with detection_power, in
  // units of the separation's noise s.d. (linearised): t quantiles on the
  // independent noise realisations' degrees of freedom, as the score test's
  // own limit (DetectionLimit) when the packing noise dominates; the normal
  // ones would be twice too optimistic with three realisations.
  const double nu = std::max<double>(1.0, static_cast<double>(o.noise_seeds.size()) - 1.0);
  const double needed =
      gsl_cdf_tdist_Pinv(1 - o.alpha / 2, nu) + gsl_cdf_tdist_Pinv(o.detection_power, nu);
  std::vector<RevealAdvice> out;
  for (const CandidateScore* c : unseen) {
    size_t k = 0;
    while (problem.candidates[k]->name != c->effect) ++k;
    const EffectParameter& q = problem.candidates[k]->parameters.front();
    RevealAdvice r;
    r.effect = c->effect;
    r.parameter = q.name;
    r.unit = q.unit;
    r.observable = c->observable;
    const auto u = unresolved.find(c->effect);
    r.unresolved = u != unresolved.end();
    r.why = r.unresolved    ? u->second
            : c->observable ? "its detection limit here, " + G(c->detection_limit) + Unit(q.unit) +
                                  ", is above its typical value " + G(typical(*c))
                            : c->not_observable;
    r.neutral = q.neutral;
    r.simulated = q.neutral + fp.step_value[k];
    r.upper = q.upper;
    r.direct_measurement = problem.candidates[k]->direct_measurement;
    // The effect at its fingerprint's strength against the calibrated
    // point: they differ on the present windows by the fingerprint, which
    // the free parameters take up (mimicked) or which is under the noise.
    std::vector<double> d = located.noise.CellMeans(-fp.response[k]);
    for (size_t w = 0; w < d.size(); ++w) d[w] = sd_old[w] > 0 ? d[w] / sd_old[w] : 0.0;
    const Explanation a{c->effect, fp.step_point[k], NAN}, b{"", problem.space, NAN};
    r.advice = RecommendNextTest(problem, located, fp, a, b, r.why, model, log, &d);
    for (auto& row : r.advice.rows)
      if (row.ok && row.separation > 0)
        row.detection_limit = q.neutral + fp.step_value[k] * needed / row.separation;
    out.push_back(r);
  }
  return out;
}

std::string RevealWords(const RevealAdvice& r) {
  std::string t = r.effect +
                  (r.unresolved   ? " is not resolved by these recordings ("
                   : r.observable ? " at a typical strength would go unseen in these recordings ("
                                  : " is not observable in these recordings (") +
                  r.why + ")";
  const NextTestRow* best = nullptr;
  for (const auto& row : r.advice.rows)
    if (row.ok && (!best || row.detection_limit < best->detection_limit)) best = &row;
  const std::string u = Unit(r.unit);
  // Where the curves cannot show it, the value can still be measured.
  const std::string direct = r.direct_measurement.empty()
                                 ? ""
                                 : " Measure it directly instead: " + r.direct_measurement + ".";
  if (!best) return t + "; the further tests could not be simulated." + direct;
  if (!(best->detection_limit <= r.upper))
    return t + "; none of the further tests simulated would show it within its range (up to " +
           G(r.upper) + u + "): the best, to " + best->test.words + ", detects it from " +
           (std::isfinite(best->detection_limit) ? G(best->detection_limit) + u : "no strength") +
           "." + direct;
  return t + "; to see it, " + best->test.words + ": that detects it from " +
         G(best->detection_limit) + u + " (linearised; its range goes up to " + G(r.upper) + u +
         ")." +
         (r.direct_measurement.empty() ? ""
                                       : " Or measure it directly: " + r.direct_measurement + ".");
}

std::string MissingForAdvisedTest(const LabData& lab, const NextTestOption& t) {
  for (const auto& [s3, layers] : t.tests) {
    const TriaxialRecord* r = lab.Find(s3, layers);
    const std::string what =
        "the advised test (" + t.words + ") needs the test at sigma3 = " + TestWords(s3, layers);
    if (!r)
      return what + ", which the recordings " + lab.source + " do not have: add it (sigma3_kPa " +
             ExactNumber(s3) + ", layers " + std::to_string(layers) + ")";
    if (t.volumetric && r->volumetric_strain.empty())
      return what + " with its volume change, which " +
             (r->source.empty() ? lab.source : r->source) +
             " does not record: add the volumetric_strain column for that test";
  }
  return "";
}

DiagnosisOptions FollowAdviceOptions(DiagnosisOptions o, const std::string& a,
                                     const std::string& b) {
  o.effects = {a};
  if (!b.empty()) o.effects.push_back(b);
  o.alpha = 0.49;
  o.refit_candidates = 2;
  o.max_effects = 1;
  o.next_tests.clear();
  o.hold_implausible = false;  // the pair at the start the advice simulated them from
  return o;
}

double PairBicGap(const DiagnosisSummary& s, const std::string& a, const std::string& b,
                  std::string* why) {
  if (s.steps.empty()) {
    if (why) *why = "neither of the pair is admissible on these recordings";
    return NAN;
  }
  const ModelStep& st = s.steps.front();
  double bic_a = NAN, bic_b = b.empty() ? st.bic_null : NAN;
  auto take = [&](const std::string& e, double bic) {
    if (e == a) bic_a = bic;
    if (!b.empty() && e == b) bic_b = bic;
  };
  take(st.effect, st.bic_after);
  for (const auto& x : st.alternatives) take(x.effect, x.bic_after);
  if (std::isnan(bic_a) || std::isnan(bic_b)) {
    if (why)
      *why = (std::isnan(bic_a) ? a : b) +
             " is not admissible on these recordings (its estimate is at or below neutral): "
             "the data reject it";
    return NAN;
  }
  return bic_b - bic_a;
}

std::string NextTestWords(const NextTestAdvice& adv) {
  if (adv.rows.empty() || !adv.rows.front().ok) return "";
  const std::string pair = adv.b.empty()
                               ? "whether " + adv.a + " is there at all"
                               : ExplanationWords(adv.a) + " from " + ExplanationWords(adv.b);
  const NextTestRow& best = adv.rows.front();
  std::string t = "These recordings do not separate " + ExplanationWords(adv.a) + " and " +
                  (adv.b.empty() ? std::string("no effect") : adv.b) + " (" + adv.why + "). ";
  if (best.separation < 2) {
    t += "None of the further tests simulated would tell " + pair +
         " by 2 noise s.d. or more; the best, to " + best.test.words + ", sets them " +
         G(best.separation) + " s.d. apart.";
    return t;
  }
  t += "To tell " + pair + ", " + best.test.words + ": expected separation " + G(best.separation) +
       " noise s.d. (" + G(best.separation_before_refit) + " before the free parameters adjust)";
  if (adv.rows.size() > 1 && adv.rows[1].ok)
    t += "; next best, " + adv.rows[1].test.words + " (" + G(adv.rows[1].separation) + ")";
  return t + ".";
}

}  // namespace demcal
