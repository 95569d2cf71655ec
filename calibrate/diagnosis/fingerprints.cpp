#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <optional>
#include <stdexcept>

#include "calibrate/diagnosis/boundary_fingerprint.h"
#include "calibrate/diagnosis/diagnosis_steps.h"
#include "calibrate/omitted_effect_score.h"
#include "objectives/number_text.h"

namespace demcal {

namespace {

// Whether candidate e is pre-screened: it must act on some pre-screen test
// (a geogrid-only effect on plain tests would read as nothing).
bool Prescreened(const DiagnosisProblem& pr, const EffectDefinition& e) {
  if (pr.screen_tests.empty()) return false;
  if (!e.geogrid_only) return true;
  for (size_t t : pr.screen_tests)
    if (pr.lab->tests[t].layers > 0) return true;
  return false;
}

// Rms over the pre-screen's tests of a's curves minus the fingerprint
// seed's base curves (q, and eps_v x 1e3 where it is compared): the lab
// cancels, so this is the rms of the residual change there. `a` holds the
// fits of the pre-screen's tests (a_subset) or of all tests.
double PrescreenRms(const DiagnosisProblem& pr, const std::vector<TestFit>& base_fits,
                    const std::vector<TestFit>& a, bool a_subset) {
  double sum = 0;
  size_t n = 0;
  for (size_t i = 0; i < pr.screen_tests.size(); ++i) {
    const size_t t = pr.screen_tests[i];
    const TestFit& fa = a.at(a_subset ? i : t);
    const TestFit& fb = base_fits.at(t);
    for (size_t k = 0; k < fb.sim.size(); ++k, ++n)
      sum += (fa.sim[k] - fb.sim[k]) * (fa.sim[k] - fb.sim[k]);
    if (std::find(pr.volumetric_tests.begin(), pr.volumetric_tests.end(), t) !=
            pr.volumetric_tests.end() &&
        fa.sim_volumetric.size() == fb.sim_volumetric.size())
      for (size_t k = 0; k < fb.sim_volumetric.size(); ++k, ++n)
        sum += kVolumetricUnit * kVolumetricUnit * (fa.sim_volumetric[k] - fb.sim_volumetric[k]) *
               (fa.sim_volumetric[k] - fb.sim_volumetric[k]);
  }
  return n ? std::sqrt(sum / n) : 0.0;
}

}  // namespace

std::vector<ParameterSpace> FreeSteps(const DiagnosisProblem& pr, std::vector<double>* steps) {
  ParameterSpace fs = pr.space;
  fs.SetFree(pr.free);
  const std::vector<double> u0 = UnitStart(fs, pr.unit);
  std::vector<ParameterSpace> pts;
  steps->clear();
  for (size_t j = 0; j < pr.free.size(); ++j) {
    std::vector<double> u = u0;
    const double h =
        u[j] + pr.options.free_step > 1.0 ? -pr.options.free_step : pr.options.free_step;
    u[j] += h;
    ParameterSpace p = fs;
    p.SetFreeValues(p.FromUnit(u));
    pts.push_back(p);
    steps->push_back(h);
  }
  return pts;
}

// Fingerprints of the free parameters and candidates (one batch), with the
// chaos probe and the pre-screen.
Fingerprints TakeFingerprints(const DiagnosisProblem& pr, const LocateResult& located,
                              ResidualEvaluator& evaluator, const DiagnosisLog& log) {
  const DiagnosisOptions& o = pr.options;
  Fingerprints fp;
  auto Log = [&](const std::string& m) {
    if (log) log(m);
  };
  ParameterSpace fs = pr.space;
  fs.SetFree(pr.free);
  const std::vector<double> u0 = UnitStart(fs, pr.unit);
  std::vector<double> steps;
  std::vector<ParameterSpace> pts = FreeSteps(pr, &steps);
  // Each candidate's point in pts (-1: linearised, no run; -2: in
  // sub_pts, the pre-screen's points on its tests only).
  std::vector<int> fd_point;
  std::vector<ParameterSpace> sub_pts;
  std::vector<size_t> sub_candidate;
  for (const auto* e : pr.candidates) {
    ParameterSpace m = ModelSpace(pr, pr.space, {e});
    std::vector<double> u = UnitStart(m, pr.unit);
    const auto names = m.FreeNames();
    const size_t ke = std::find(names.begin(), names.end(),
                                "effect." + e->name + "." + e->parameters.front().name) -
                      names.begin();
    // The step is the effect's typical strength, as its table says: where
    // the physical upper bound caps the refit's range below typical /
    // free_step, a step of free_step in unit coordinates would be smaller
    // (membrane_restraint: 500 instead of 2000 N/m, a response under the
    // chaos at scale 3).
    const CalibrationParameter* c = m.Find(names[ke]);
    const EffectParameter& q = e->parameters.front();
    const double target = std::min(q.neutral + q.typical, c->upper);
    fp.unit_step.push_back((target - c->lower) / (c->upper - c->lower));
    u.at(ke) += fp.unit_step.back();  // the effect coordinate, from neutral (0)
    m.SetFreeValues(m.FromUnit(u));
    fp.step_value.push_back(m.Find(names[ke])->value - q.neutral);
    fp.step_point.push_back(m);
    std::vector<double> lin;
    // Linearised only on q (its volumetric response is not first-order
    // known): with volumetric residuals, a finite difference.
    if (o.linearised_boundary && pr.volumetric_tests.empty() &&
        LinearisedBoundaryResponse(e->name, fp.step_value.back(), located.fingerprint_base_fits,
                                   &lin)) {
      fp.linearised.push_back(Eigen::Map<Eigen::VectorXd>(lin.data(), lin.size()));
      fd_point.push_back(-1);
    } else if (Prescreened(pr, *e)) {
      fp.linearised.emplace_back();
      fd_point.push_back(-2);
      sub_candidate.push_back(fd_point.size() - 1);
      sub_pts.push_back(m);
    } else {
      fp.linearised.emplace_back();
      fd_point.push_back(static_cast<int>(pts.size()));
      pts.push_back(m);
    }
  }
  // The chaos probe: every free parameter moved by 1e-9 of its range. Its
  // difference from the base run is pure trajectory divergence, the part
  // of every fingerprint that is not the effect's response.
  {
    std::vector<double> u = u0;
    for (double& v : u) v = v + 1e-9 > 1.0 ? v - 1e-9 : v + 1e-9;
    ParameterSpace p = fs;
    p.SetFreeValues(p.FromUnit(u));
    pts.push_back(p);
  }
  size_t linearised = 0;
  for (int k : fd_point) linearised += k == -1;
  Log("name: fingerprints of " + std::to_string(pr.free.size()) + " free parameter(s) and " +
      std::to_string(pr.candidates.size()) + " candidate effect(s)" +
      (linearised ? " (" + std::to_string(linearised) + " linearised from the base run)" : ""));
  // Fingerprints on the first noise seed, not on the model's packings: a
  // finite difference carries the chaotic divergence of its trajectory
  // minus its base run's noise, and on the model's own packings that base
  // noise is also in the residual, which makes any noisy fingerprint look
  // like an explanation. On another packing the two are independent.
  // Multi-fidelity (fingerprint_scale): the same differences at a coarser
  // scale, against a base run there on the same packings; the residuals
  // and the noise they are tested against stay at the diagnosis' scale.
  const bool cheap = o.fingerprint_scale > 0 && o.fingerprint_scale != o.scale;
  const std::vector<uint64_t> fp_seeds = cheap && !o.fingerprint_seeds.empty()
                                             ? o.fingerprint_seeds
                                             : std::vector<uint64_t>{o.noise_seeds.front()};
  // The cheap runs go through a second evaluator on the same model (one
  // executor, one journal), its problem the same but for the scale.
  std::optional<DiagnosisProblem> cheap_problem;
  std::optional<ResidualEvaluator> cheap_evaluator;
  if (cheap) {
    cheap_problem.emplace(pr);
    cheap_problem->settings.scale = o.fingerprint_scale;
    cheap_evaluator.emplace(*cheap_problem, evaluator.model());
    Log("name: fingerprints at scale " + G(o.fingerprint_scale) + " on " +
        std::to_string(fp_seeds.size()) +
        " packing(s), against a base run there; residuals and noise at scale " + G(o.scale));
  }
  ResidualEvaluator& fe = cheap ? *cheap_evaluator : evaluator;
  if (!sub_pts.empty())
    Log("name: " + std::to_string(sub_pts.size()) +
        " candidate(s) first on the pre-screen's tests (sigma3 " +
        ExactNumber((*pr.lab).tests[pr.screen_tests.front()].sigma3_kpa) + " kPa)");
  std::vector<ParameterSpace> all = pts;
  all.insert(all.end(), sub_pts.begin(), sub_pts.end());
  std::vector<const LabData*> labs(pts.size(), &(*pr.lab));
  labs.resize(all.size(), &pr.screen_lab);
  if (cheap) {  // the cheap base, in the same batch
    all.push_back(pr.space);
    labs.push_back(pr.lab);
  }
  auto ev = fe.EvaluateOn(all, labs, fp_seeds);
  Evaluated cheap_base;
  if (cheap) {
    cheap_base = ev.back();
    ev.pop_back();
    if (!cheap_base.ok)
      throw std::runtime_error("the base run at the fingerprint scale " + G(o.fingerprint_scale) +
                               " failed: " + cheap_base.error +
                               "; give another --fingerprint-scale, or none");
  }
  const Eigen::VectorXd& base_r = cheap ? cheap_base.r : located.fingerprint_base_r;
  const std::vector<TestFit>& base_fits = cheap ? cheap_base.fits : located.fingerprint_base_fits;
  const std::vector<Evaluated> sub_ev(ev.begin() + pts.size(), ev.end());
  ev.resize(pts.size());
  // A free parameter's step that fails (a blow-up at a stiffer or
  // rougher point) is retried on the other side.
  for (size_t j = 0; j < pr.free.size(); ++j) {
    if (ev[j].ok) continue;
    Log("name: the step of " + pr.free[j] + " failed (" + ev[j].error +
        "); retrying the other side");
    std::vector<double> u = u0;
    steps[j] = -steps[j];
    u[j] = std::clamp(u[j] + steps[j], 0.0, 1.0);
    ParameterSpace p = fs;
    p.SetFreeValues(p.FromUnit(u));
    ev[j] = fe.Evaluate({p}, fp_seeds)[0];
    if (!ev[j].ok)
      throw std::runtime_error("the finite difference of " + pr.free[j] +
                               " failed on both sides: " + ev[j].error +
                               "; leave it out with --free or lower --free-step");
  }
  const Eigen::Index n = located.base.r.size();
  fp.free_jacobian = Eigen::MatrixXd(n, static_cast<Eigen::Index>(pr.free.size()));
  for (size_t j = 0; j < pr.free.size(); ++j)
    fp.free_jacobian.col(j) = (ev[j].r - base_r) / steps[j];
  // The pre-screen: candidates whose response on its tests is under
  // prescreen_signal_to_chaos times the chaos probe's there stop; the
  // others run on the remaining tests (their pre-screen runs are journal
  // hits). Without the probe (it failed) every candidate runs on.
  fp.screened.assign(pr.candidates.size(), false);
  fp.prescreen_rms.assign(pr.candidates.size(), 0.0);
  fp.prescreen_ratio.assign(pr.candidates.size(), 0.0);
  if (!sub_pts.empty()) {
    const Evaluated& probe = ev.back();
    const double chaos = probe.ok ? PrescreenRms(pr, base_fits, probe.fits, false) : 0.0;
    std::vector<ParameterSpace> go;
    std::string screened_names;
    for (size_t i = 0; i < sub_pts.size(); ++i) {
      const size_t c = sub_candidate[i];
      if (sub_ev[i].ok && chaos > 0) {
        fp.prescreen_rms[c] = PrescreenRms(pr, base_fits, sub_ev[i].fits, true);
        fp.prescreen_ratio[c] = fp.prescreen_rms[c] / chaos;
        Log("name: pre-screen " + pr.candidates[c]->name + " " + G(fp.prescreen_rms[c]) +
            " kPa rms (" + G(fp.prescreen_ratio[c]) + "x the chaos)");
        if (fp.prescreen_ratio[c] < o.prescreen_signal_to_chaos) {
          fp.screened[c] = true;
          screened_names += (screened_names.empty() ? "" : ", ") + pr.candidates[c]->name + " (" +
                            G(fp.prescreen_ratio[c]) + "x)";
          continue;
        }
      }
      // A failed pre-screen run is rerun in full (from the journal) and
      // reported as a failed fingerprint.
      fd_point[c] = static_cast<int>(pts.size() + go.size());
      go.push_back(sub_pts[i]);
    }
    Log("name: pre-screen chaos " + G(chaos) + " kPa rms; " +
        (screened_names.empty() ? std::string("none") : screened_names) + " under " +
        G(o.prescreen_signal_to_chaos) + "x: not run on the other tests; " +
        std::to_string(go.size()) + " run on");
    if (!go.empty()) {
      const auto ev2 = fe.Evaluate(go, fp_seeds);
      ev.insert(ev.end(), ev2.begin(), ev2.end());
    }
  }
  for (size_t c = 0; c < pr.candidates.size(); ++c) {
    if (fp.screened[c]) {
      fp.response.push_back(Eigen::VectorXd::Zero(n));  // not used: never tested
      fp.ok.push_back(true);
      fp.error.emplace_back();
      continue;
    }
    if (fd_point[c] < 0) {
      fp.response.push_back(fp.linearised[c]);
      fp.ok.push_back(true);
      fp.error.emplace_back();
      continue;
    }
    const Evaluated& e = ev[fd_point[c]];
    Eigen::VectorXd je = e.ok ? Eigen::VectorXd(e.r - base_r) : Eigen::VectorXd::Zero(n);
    fp.response.push_back(je);
    fp.ok.push_back(e.ok);
    fp.error.push_back(e.error);
  }
  const Evaluated& probe = ev[pts.size() - 1];
  if (probe.ok) {
    fp.chaos_rms_kpa = std::sqrt((probe.r - base_r).squaredNorm() / n);
    Log("name: chaos probe (1e-9 move) differs from its base run by " + G(fp.chaos_rms_kpa) +
        " kPa rms");
  } else {
    Log("name: the chaos probe failed (" + probe.error + "); fingerprints are not screened");
  }
  return fp;
}

std::vector<CandidateScore> ScoreCandidates(const DiagnosisProblem& pr, const LocateResult& located,
                                            const Fingerprints& fp, const Eigen::VectorXd& r,
                                            const std::vector<size_t>& on) {
  const DiagnosisOptions& o = pr.options;
  const Eigen::VectorXd w = located.noise.weight;
  Eigen::MatrixXd J(fp.free_jacobian.rows(),
                    fp.free_jacobian.cols() + static_cast<Eigen::Index>(on.size()));
  J.leftCols(fp.free_jacobian.cols()) = fp.free_jacobian;
  for (size_t k = 0; k < on.size(); ++k) J.col(fp.free_jacobian.cols() + k) = fp.response[on[k]];
  const Eigen::MatrixXd Jw = w.asDiagonal() * J;
  const Eigen::VectorXd rw = r.cwiseProduct(w);
  const std::vector<Eigen::VectorXd> nw = located.noise.WhitenedIndependent();
  const Eigen::VectorXd white = located.noise.white_kpa2.cwiseProduct(w).cwiseProduct(w);
  // Cross-validated: tested on the held-out rows, as errors of the fit to
  // the others.
  const std::vector<bool> held =
      pr.cross_validated() ? HeldRows(pr, located.noise) : std::vector<bool>{};
  const Eigen::MatrixXd P = held.empty() ? Eigen::MatrixXd() : HeldOutPrediction(Jw, held);
  std::vector<CandidateScore> out;
  for (size_t c = 0; c < pr.candidates.size(); ++c) {
    if (std::find(on.begin(), on.end(), c) != on.end()) continue;
    const EffectDefinition& d = *pr.candidates[c];
    const EffectParameter& q = d.parameters.front();
    CandidateScore cs;
    cs.effect = d.name;
    cs.parameter = q.name;
    cs.unit = q.unit;
    cs.description = d.description;
    cs.step = q.neutral + fp.step_value[c];
    cs.ok = fp.ok[c];
    cs.error = fp.error[c];
    if (!cs.ok) {
      cs.admissible = false;
      out.push_back(cs);
      continue;
    }
    if (fp.screened[c]) {
      cs.fingerprint_method = "prescreened";
      cs.fingerprint_rms_kpa = fp.prescreen_rms[c];
      cs.signal_to_chaos = fp.prescreen_ratio[c];
      cs.above_chaos = false;
      cs.admissible = false;
      cs.observable = false;
      cs.not_observable =
          "at its typical strength its response on the pre-screen's tests is within the packing "
          "chaos (not scored further)";
      out.push_back(cs);
      continue;
    }
    cs.fingerprint_rms_kpa = std::sqrt(fp.response[c].squaredNorm() / fp.response[c].size());
    const Eigen::VectorXd fw = fp.response[c].cwiseProduct(w);
    const OmittedEffectScore t = held.empty()
                                     ? ScoreOmittedEffect(rw, Jw, fw, nw, white)
                                     : ScoreOnHeldOutPrediction(rw, P, held, fw, nw, white);
    cs.statistic = t.statistic;
    cs.p_value = t.p_value;
    cs.explained_fraction = t.explained_fraction;
    cs.identifiable = t.identifiable;
    cs.estimate = q.neutral + t.strength * fp.step_value[c];
    cs.estimate_se = t.strength_se * std::fabs(fp.step_value[c]);
    // A response no larger than a 1e-9 move's divergence is chaos, not the
    // effect: the score test would read a random vector as a shape. A
    // linearised fingerprint has no divergence in it: not screened.
    cs.signal_to_chaos =
        fp.chaos_rms_kpa > 0 ? cs.fingerprint_rms_kpa / fp.chaos_rms_kpa : HUGE_VAL;
    cs.fingerprint_method = fp.linearised[c].size() > 0 ? "linearised" : "finite_difference";
    cs.above_chaos = fp.linearised[c].size() > 0 || cs.signal_to_chaos >= o.min_signal_to_chaos;
    cs.admissible = t.identifiable && t.strength > 0 && cs.above_chaos;
    const double limit = DetectionLimit(t, o.alpha, o.detection_power);
    const double reach = q.upper - q.neutral;  // the strongest admissible effect
    cs.detection_limit =
        std::isfinite(limit) ? q.neutral + limit * std::fabs(fp.step_value[c]) : HUGE_VAL;
    if (!(cs.fingerprint_rms_kpa > 0)) {
      cs.observable = false;
      cs.not_observable =
          "it does not act on these recordings (no response at all, e.g. a grid effect on plain "
          "tests)";
    } else if (!t.identifiable) {
      cs.observable = false;
      cs.not_observable = "the free parameters reproduce its response on these recordings";
    } else if (!cs.above_chaos) {
      cs.observable = false;
      cs.not_observable = "its response at the step is within the packing chaos";
    } else if (limit * std::fabs(fp.step_value[c]) > reach) {
      cs.observable = false;
      cs.not_observable = "even its strongest admissible value (" + G(q.upper) + Unit(q.unit) +
                          ") stays below the detection limit: its response on these tests is "
                          "smaller than their noise (e.g. a rate effect in single-rate, "
                          "quasi-static tests)";
    }
    if (t.identifiable)
      for (size_t k = 0; k < located.noise.cells.size(); ++k) {
        double before = 0, after = 0;
        for (int i : located.noise.cells[k].points) {
          before += t.projected_residual[i] * t.projected_residual[i];
          const double a = t.projected_residual[i] - t.removed[i];
          after += a * a;
        }
        if (located.windows[k].exceeds && before > 0 && after < 0.5 * before) {
          const LocatedWindow& lw = located.windows[k];
          cs.explains.push_back("sigma3 " + ExactNumber(lw.sigma3_kpa) + " kPa, " +
                                std::to_string(lw.layers) + " layer(s), " + lw.window);
        }
      }
    out.push_back(cs);
  }
  std::stable_sort(out.begin(), out.end(), [](const CandidateScore& a, const CandidateScore& b) {
    if (a.admissible != b.admissible) return a.admissible;
    return a.statistic > b.statistic;
  });
  return out;
}

}  // namespace demcal
