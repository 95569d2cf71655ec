#include <fmt/format.h>
#include <gsl/gsl_cdf.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <functional>
#include <map>
#include <set>
#include <stdexcept>

#include "calibrate/diagnosis/diagnosis_steps.h"
#include "calibrate/diagnosis/parameter_profile.h"
#include "calibrate/omitted_effect_score.h"
#include "calibrate/optimizer.h"
#include "calibrate/profile_interval.h"
#include "objectives/number_text.h"

namespace demcal {

namespace {

// The model step's working state over its refits: the exact unit
// coordinates of the current point and the finite-difference Jacobian
// columns taken so far for linearised fingerprints.
class ModelStepper {
 public:
  ModelStepper(const DiagnosisProblem& problem, const LocateResult& located_in,
               const Fingerprints& fingerprints, ResidualEvaluator& evaluator,
               const DiagnosisLog& log, bool flagged)
      : flagged_(flagged),
        pr(problem),
        located(located_in),
        fp(fingerprints),
        o(problem.options),
        evaluator_(evaluator),
        log_(log) {
    state.unit = problem.unit;
  }

  size_t CandidateIndex(const std::string& name) const {
    for (size_t c = 0; c < pr.candidates.size(); ++c)
      if (pr.candidates[c]->name == name) return c;
    throw std::logic_error("unknown candidate " + name);
  }

  // The Jacobian column of candidate c in a refit: its fingerprint, except
  // that a linearised one is replaced by a finite difference at the same
  // step (one batch, on the fingerprint seed, the first time): the
  // linearisation has the response's shape, which is all the score test
  // needs, but not its size at a typical strength, where the confinement it
  // changes feeds back into the dilation (docs/diagnosis.md).
  Eigen::VectorXd RefitColumn(size_t c) {
    if (fp.linearised.at(c).size() == 0) return fp.response.at(c);
    auto it = state.refit_column.find(c);
    if (it == state.refit_column.end()) {
      const Evaluated e = evaluator_.Evaluate({fp.step_point.at(c)}, {o.noise_seeds.front()})[0];
      Log("model: finite-difference Jacobian column of " + pr.candidates[c]->name +
          (e.ok ? "" : " failed (" + e.error + "); using its linearised fingerprint"));
      it =
          state.refit_column
              .emplace(c, e.ok ? Eigen::VectorXd(e.r - located.fingerprint_base_r) : fp.response[c])
              .first;
    }
    return it->second;
  }

  // The Jacobian of step 2 (free parameters and fingerprints, per unit
  // coordinate, whitened) for the free parameters of `ms`.
  Eigen::MatrixXd WhitenedJacobian(const ParameterSpace& ms) {
    const auto names = ms.FreeNames();
    Eigen::MatrixXd J(fp.free_jacobian.rows(), static_cast<Eigen::Index>(names.size()));
    for (size_t j = 0; j < names.size(); ++j) {
      const auto fit = std::find(pr.free.begin(), pr.free.end(), names[j]);
      if (fit != pr.free.end()) {
        J.col(j) = fp.free_jacobian.col(fit - pr.free.begin());
      } else if (const auto ex = state.extra_column.find(names[j]);
                 ex != state.extra_column.end()) {
        J.col(j) = ex->second;
      } else {
        size_t c = 0;
        while (c < pr.candidates.size() &&
               names[j] != "effect." + pr.candidates[c]->name + "." +
                               pr.candidates[c]->parameters.front().name)
          ++c;
        J.col(j) = RefitColumn(c) / fp.unit_step.at(c);  // per unit coordinate
        // A widened range: a unit coordinate spans more of the strength.
        const CalibrationParameter* in_ms = ms.Find(names[j]);
        const EffectParameter& q = pr.candidates[c]->parameters.front();
        const double usual = std::min(q.upper, q.neutral + q.typical / o.free_step) - q.neutral;
        if (in_ms->upper - in_ms->lower != usual) J.col(j) *= (in_ms->upper - in_ms->lower) / usual;
      }
    }
    return located.noise.weight.asDiagonal() * J;
  }

  // One Ceres refit of `ms`'s free parameters from the current point.
  struct Refitted {
    OptimizerSummary summary;
    ParameterSpace fit;
    Evaluated best;
    // The polish's finite-difference Jacobian at `best` (whitened, per unit
    // coordinate); empty without a polish or when its last one was taken
    // elsewhere.
    Eigen::MatrixXd jacobian;
  };
  Refitted Refit(const ParameterSpace& ms) { return Refit(ms, state.unit); }
  // From unit coordinates `start` (a name missing from it starts at 0, the
  // neutral value of an effect).
  Refitted Refit(const ParameterSpace& ms, const std::map<std::string, double>& start) {
    OptimizerOptions oo;
    oo.global = "none";
    oo.local = "ceres";
    oo.ceres_iterations = o.ceres_iterations;
    oo.derivative_step = o.free_step;
    // Start near the Gauss-Newton step: the Jacobian is the fingerprints
    // the score test already relied on, and the default radius (half a step)
    // left a concealed effect's refit at half its strength in three
    // iterations (docs/diagnosis.md).
    oo.initial_trust_region_radius = 1e3;
    {
      const Eigen::MatrixXd Jw = WhitenedJacobian(ms);
      oo.frozen_jacobian.resize(Jw.size());
      for (Eigen::Index i = 0; i < Jw.rows(); ++i)
        for (Eigen::Index j = 0; j < Jw.cols(); ++j)
          oo.frozen_jacobian[i * Jw.cols() + j] = Jw(i, j);
    }
    const Eigen::VectorXd w = located.noise.weight;
    std::map<std::string, Evaluated> seen;
    auto evaluate = [&](const std::vector<std::vector<double>>& us) {
      std::vector<ParameterSpace> pts;
      for (const auto& u : us) {
        ParameterSpace p = ms;
        p.SetFreeValues(p.FromUnit(u));
        pts.push_back(p);
      }
      const auto ev = evaluator_.Evaluate(pts, o.packing_seeds);
      std::vector<PointEvaluation> out(us.size());
      for (size_t i = 0; i < us.size(); ++i) {
        out[i].ok = ev[i].ok;
        out[i].error = ev[i].error;
        if (!ev[i].ok) continue;
        const Eigen::VectorXd rw = ev[i].r.cwiseProduct(w);
        out[i].residuals.assign(rw.data(), rw.data() + rw.size());
        out[i].objective = rw.squaredNorm();
        std::string key;
        for (double v : us[i]) key += ExactNumber(v) + ",";
        seen[key] = ev[i];
      }
      return out;
    };
    Refitted out{Minimize(evaluate, UnitStart(ms, start), oo), ms, {}, {}};
    if (o.polish_iterations > 0) {
      OptimizerOptions po = oo;
      po.frozen_jacobian.clear();
      po.ceres_iterations = o.polish_iterations;
      po.initial_trust_region_radius = 1.0;  // differences of a chaotic response
      const OptimizerSummary p = Minimize(evaluate, out.summary.best_unit, po);
      Log("model: polish (" + std::to_string(p.evaluations) + " points, " + p.local_message +
          "): objective " + G(out.summary.best_objective) + " -> " + G(p.best_objective));
      out.summary.evaluations += p.evaluations;
      out.summary.local_message += "; polish: " + p.local_message;
      if (p.best_objective < out.summary.best_objective) {
        out.summary.best_unit = p.best_unit;
        out.summary.best_objective = p.best_objective;
        out.summary.best_residuals = p.best_residuals;
      }
      const auto& x = out.summary.best_unit;
      std::vector<double> jac = p.jacobian;
      if (jac.empty() || p.jacobian_unit != x) {
        // The polish's last Jacobian is not at the best point (that was one
        // of its difference points, or it took none): one batch of forward
        // differences there, as the polish takes them.
        jac =
            ForwardDifferenceJacobian(evaluate, x, out.summary.best_residuals, po.derivative_step);
        out.summary.evaluations += static_cast<int>(x.size());
      }
      if (!jac.empty()) {
        const auto n = static_cast<Eigen::Index>(x.size());
        out.jacobian = Eigen::Map<
            const Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>(
            jac.data(), static_cast<Eigen::Index>(jac.size()) / n, n);
      }
    }
    out.fit.SetFreeValues(out.fit.FromUnit(out.summary.best_unit));
    std::string key;
    for (double v : out.summary.best_unit) key += ExactNumber(v) + ",";
    out.best = seen.at(key);
    return out;
  }

  // Trial steps from unit coordinates `start` (whitened residuals `r`
  // there) in one batch: the frozen Jacobian's Gauss-Newton step, a
  // quarter and a sixteenth of it, inside the unit box. The best one if it
  // lowers the objective below r's; nothing otherwise. A refit from
  // `start` spends its few iterations halving a step that, for an effect
  // whose response saturates, overshoots by tens of times (its column is
  // a secant at the typical strength): on a closed form it stayed at the
  // neutral value where these steps find the effect (the seed diagnosis:
  // three contenders refitted from the null refit's end, ~4 batches of the
  // 12 tests each, all ending at the neutral value).
  struct Probed {
    bool lowered = false;
    std::map<std::string, double> start;  // its unit coordinates
    int evaluations = 0;
  };
  Probed Probe(const ParameterSpace& ms, const std::map<std::string, double>& start,
               const Eigen::VectorXd& r) {
    Probed out;
    const Eigen::MatrixXd J = WhitenedJacobian(ms);
    const Eigen::VectorXd step = J.completeOrthogonalDecomposition().solve(-r);
    const std::vector<double> x0 = UnitStart(ms, start);
    const auto names = ms.FreeNames();
    std::vector<ParameterSpace> pts;
    std::vector<std::vector<double>> xs;
    for (const double t : {1.0, 0.25, 0.0625}) {
      std::vector<double> x = x0;
      for (size_t j = 0; j < x.size(); ++j)
        x[j] = std::clamp(x0[j] + t * step[static_cast<Eigen::Index>(j)], 0.0, 1.0);
      ParameterSpace p = ms;
      p.SetFreeValues(p.FromUnit(x));
      pts.push_back(p);
      xs.push_back(std::move(x));
    }
    const auto ev = evaluator_.Evaluate(pts, o.packing_seeds);
    out.evaluations = static_cast<int>(pts.size());
    double best = r.squaredNorm();
    for (size_t i = 0; i < ev.size(); ++i) {
      if (!ev[i].ok) continue;
      const double obj = ev[i].r.cwiseProduct(located.noise.weight).squaredNorm();
      if (obj < best) {
        best = obj;
        out.lowered = true;
        out.start = start;
        for (size_t j = 0; j < names.size(); ++j) out.start[names[j]] = xs[i][j];
      }
    }
    return out;
  }

  // The current point's unit coordinates with `w`'s free parameters where
  // its refit ended: the start of a refit that goes on from there.
  std::map<std::string, double> EndOf(const Refitted& w) const {
    std::map<std::string, double> end = state.unit;
    const auto names = w.fit.FreeNames();
    for (size_t j = 0; j < names.size(); ++j) end[names[j]] = w.summary.best_unit[j];
    return end;
  }

  // The standard error of free parameter `name` at a polished refit, from
  // the refit's own Jacobian there (marginal over the other free
  // parameters, the noise realisations' variance), converted from the unit
  // coordinate to the parameter's unit. Along a valley the effect shares
  // with the free parameters the projection leaves little of its column and
  // the error is large, as it should be; the linearised one at the start
  // does not see a response that saturates (docs/studies/diagnosis_selftest.md,
  // "Session 16").
  double RefitStandardError(const Refitted& w, const std::string& name) const {
    const auto names = w.fit.FreeNames();
    const auto k =
        static_cast<Eigen::Index>(std::find(names.begin(), names.end(), name) - names.begin());
    if (k >= w.jacobian.cols()) throw std::logic_error("no free parameter " + name);
    const Eigen::VectorXd white = located.noise.white_kpa2.cwiseProduct(located.noise.weight)
                                      .cwiseProduct(located.noise.weight);
    const double se_unit =
        MarginalStandardError(w.jacobian, k, located.noise.WhitenedIndependent(), white);
    // d(value)/d(unit) at the point, by a central difference of the map.
    std::vector<double> lo = w.summary.best_unit, hi = lo;
    const double h = 1e-6;
    lo[k] -= h;
    hi[k] += h;
    const double dvdu = (w.fit.FromUnit(hi)[k] - w.fit.FromUnit(lo)[k]) / (2 * h);
    return se_unit * std::fabs(dvdu);
  }

  // The interval of parameter `name` of the refit `w` from its profile
  // (parameter_profile.h), with the null refit's whitened residuals `null_r`
  // at the neutral value (empty: run that point too). `better`: set to the
  // profile's run point inside the interval to take instead of the refit's
  // (ProfileResult::better), else left alone.
  void Profile(const Refitted& w, const std::string& name, const Eigen::VectorXd& null_r,
               ModelStep* st, double admissible_hi = -HUGE_VAL, Refitted* better = nullptr) {
    ProfileRequest rq;
    rq.name = name;
    rq.fit = w.fit;
    rq.best_unit = w.summary.best_unit;
    rq.best = w.best;
    rq.best_objective = w.summary.best_objective;
    rq.jacobian = WhitenedJacobian(w.fit);
    rq.null_r = null_r;
    rq.admissible_hi = admissible_hi;
    rq.want_better = better != nullptr;
    rq.run_chaos_kpa = fp.chaos_rms_kpa;
    ProfileResult res = ProfileParameter(rq, located.noise, o, evaluator_, log_);
    st->interval = std::move(res.interval);
    if (better && res.better) {
      *better = w;
      better->summary.best_unit = res.better->unit;
      better->summary.best_objective = res.better->objective;
      better->fit.SetFreeValues(better->fit.FromUnit(better->summary.best_unit));
      better->best = std::move(res.better->eval);
      better->jacobian.resize(0, 0);  // the polish's, at the refit's point
    }
  }

  // 3. Switch on the best significant candidate, refit, keep if BIC falls;
  // then the next. The comparison is against the same refit without the
  // candidate (the null refit), not against the starting point: on a chaotic
  // DEM objective any refit of the free parameters finds a luckier point, so
  // a BIC drop from the start alone credits the candidate with what the
  // refit of the others did (session 6: membrane_restraint "kept" at a
  // value whose radial stress is under 0.5 kPa).
  ModelResult Run(const std::vector<CandidateScore>& ranking_in) {
    ParameterSpace at = pr.space;
    Eigen::VectorXd r = located.base.r;
    std::vector<size_t> on;
    std::vector<CandidateScore> ranking = ranking_in;
    double bic = located.bic_before;
    ModelResult res;
    res.after = located.base.fits;
    res.bic_after = bic;
    res.params_after = pr.params;
    for (int step = 0; step < o.max_effects; ++step) {
      // The significant candidates refitted at this step, best-ranked first;
      // from a flagged calibrated point every admissible one up to
      // flagged_refit_candidates (the first step only: after it the point
      // is a refit's).
      const bool wide = flagged_ && step == 0 && o.flagged_refit_candidates > 0;
      const int cap =
          wide ? std::max(o.refit_candidates, o.flagged_refit_candidates) : o.refit_candidates;
      std::vector<const CandidateScore*> contenders;
      auto choose = [&] {
        contenders.clear();
        for (const auto& c : ranking)
          if (c.admissible && (c.p_value < o.alpha || wide) &&
              static_cast<int>(contenders.size()) < cap)
            contenders.push_back(&c);
      };
      choose();
      // Nothing significant where the start differs from the recordings by
      // more than the noise: the free parameters' linear span covers the
      // mismatch, so the null refit (below) says whether they remove it —
      // the calibration had not converged — before "nothing is missing".
      const bool located_any = std::any_of(located.windows.begin(), located.windows.end(),
                                           [](const LocatedWindow& w) { return w.exceeds; });
      if (contenders.empty() && !(step == 0 && located_any && o.null_refit)) break;
      std::vector<const EffectDefinition*> effects;
      for (size_t k : on) effects.push_back(pr.candidates[k]);
      const int k_null = static_cast<int>(pr.free.size() + on.size());
      // One null refit for all contenders: it does not depend on them.
      double bic_null = bic;
      ParameterSpace null_point;
      int null_evaluations = 0;
      std::vector<TestFit> fits_null;
      Eigen::VectorXd null_r;  // whitened, for the profile's neutral point
      double objective_null = 0;
      std::map<std::string, double> null_unit;  // where it ended; empty: not better
      Evaluated null_best;                      // its runs there
      // Its rounds stopped by null_refit_rounds while still lowering BIC:
      // a contender given a refit more (from the profile's point, below)
      // is compared against one more round of it, not against a refit cut
      // short.
      bool null_capped = false;
      Refitted null_fit;
      const ParameterSpace ns = ModelSpace(pr, at, effects, state.widened);
      auto take_null = [&] {
        bic_null = located.noise.Bic(null_fit.best.r, k_null);
        fits_null = null_fit.best.fits;
        null_r = null_fit.best.r.cwiseProduct(located.noise.weight);
        objective_null = null_fit.summary.best_objective;
        null_point = null_fit.fit;
        null_best = null_fit.best;
      };
      // One more refit from `start` (by default its own end); true if it
      // lowered BIC (and was taken).
      auto null_round = [&](const std::string& what, std::map<std::string, double> start) {
        Refitted again = Refit(ns, start.empty() ? EndOf(null_fit) : start);
        null_evaluations += again.summary.evaluations;
        const double bic_again = located.noise.Bic(again.best.r, k_null);
        Log("model: null refit " + what + ": BIC " + G(bic_null) + " -> " + G(bic_again));
        if (bic_again >= bic_null) return false;
        null_fit = std::move(again);
        take_null();
        return true;
      };
      if (o.null_refit) {
        Log("model: null refit of " + std::to_string(ns.FreeCount()) +
            " parameters, no further effect (Ceres)");
        null_fit = Refit(ns);
        null_evaluations = null_fit.summary.evaluations;
        take_null();
        // Further rounds from its own end while one still lowers BIC by
        // min_bic_drop (DiagnosisOptions::null_refit_rounds).
        double last = bic;
        int round = 2;
        for (; round <= o.null_refit_rounds && bic_null <= last - o.min_bic_drop; ++round) {
          last = bic_null;
          if (!null_round("round " + std::to_string(round), {})) break;
        }
        null_capped = round > o.null_refit_rounds && bic_null <= last - o.min_bic_drop;
        Log("model: null refit BIC " + G(bic) + " -> " + G(bic_null));
        if (bic_null < bic) null_unit = EndOf(null_fit);
        // Scored again where the free parameters alone ended: the score
        // test assumes the model without the candidate at its optimum, and
        // at an unconverged start a nonlinear response of the free
        // parameters reads as a candidate's. When nothing was significant
        // at the start, the contenders are refitted from there too.
        if (!null_unit.empty()) {
          const bool none_at_start = contenders.empty();
          ranking = ScoreCandidates(pr, located, fp, null_fit.best.r, on);
          choose();
          if (none_at_start) state.unit = null_unit;
          Log("model: " + std::to_string(contenders.size()) +
              " significant contender(s) at the null refit's end");
        }
      }
      // The calibrated point was short of its optimum: said, with the null
      // refit as the result, unless a candidate is kept below.
      const bool unconverged = step == 0 && o.null_refit && bic_null <= bic - o.min_bic_drop;
      auto note_unconverged = [&] {
        UnconvergedCalibration& u = res.unconverged;
        u.found = true;
        u.bic_before = bic;
        u.bic_after = bic_null;
        u.evaluations = null_evaluations;
        u.strongest.clear();
        u.strongest_p = 1;
        if (!ranking.empty()) {
          u.strongest = ranking.front().effect;
          u.strongest_p = ranking.front().p_value;
        }
        res.after = fits_null;
        res.bic_after = bic_null;
        ParameterSpace np = null_point;
        np.SetFree({});
        res.params_after = ParamsFromSpace(np);
        res.params_after.effects = EffectsFromSpace(np);
      };
      if (contenders.empty()) {
        if (unconverged) note_unconverged();
        break;
      }
      if (wide && contenders.size() > 1)
        Log("model: the calibrated point has parameters at a limit; refitting " +
            std::to_string(contenders.size()) + " admissible candidates, significant or not");
      // Each contender's refit; the step takes the one with the lowest BIC
      // (the score test is linear at the start, the refit is not: two
      // candidates with near-parallel fingerprints rank by luck of the
      // noise, their refits by what they explain).
      ModelStep st;
      Refitted with;
      std::map<std::string, double> with_widened;  // its ranges
      size_t ci = 0;
      std::vector<ModelStep::Alternative> tried;
      for (const CandidateScore* c : contenders) {
        const size_t cc = CandidateIndex(c->effect);
        std::vector<const EffectDefinition*> e = effects;
        e.push_back(pr.candidates[cc]);
        const ParameterSpace ms = ModelSpace(pr, at, e, state.widened);
        Log("model: " + c->effect + " switched on, refitting " + std::to_string(ms.FreeCount()) +
            " parameters (Ceres)");
        Refitted w = Refit(ms);
        // A refit with the contender contains the null refit (the contender
        // at its neutral value): ending above it means the start misled it
        // (a calibration short of its optimum, a response far from linear;
        // on the DEM user workflow BIC 58.5 against the null refit's 46.2).
        // Refitted again from the null refit's end, where it starts at the
        // null objective and can only go down; the better of the two. Not
        // the first choice: from there the free parameters may already
        // stand in for the contender (a concealed pore pressure refitted to
        // 3.9e6 Pa from it, 4.7e6 from the start; truth 6e6).
        if (!null_unit.empty() && w.summary.best_objective > objective_null) {
          Log("model: " + c->effect + " refit ended above the null refit (objective " +
              G(w.summary.best_objective) + " > " + G(objective_null) +
              "); probing from the null refit's end");
          const Probed pb = Probe(ms, null_unit, null_r);
          int both = w.summary.evaluations + pb.evaluations;
          if (pb.lowered) {
            Log("model: " + c->effect +
                ": a step from the null refit's end lowers the objective; "
                "refitting from there");
            Refitted again = Refit(ms, pb.start);
            both += again.summary.evaluations;
            if (again.summary.best_objective < w.summary.best_objective) w = std::move(again);
          } else {
            // Its best point is the null refit's with the contender at its
            // neutral value: the model without it, whose runs those are.
            Log("model: " + c->effect +
                ": no step from the null refit's end lowers the "
                "objective; it stays at its neutral value there");
            w.summary.best_unit = UnitStart(ms, null_unit);
            w.summary.best_objective = objective_null;
            w.summary.best_residuals.assign(null_r.data(), null_r.data() + null_r.size());
            w.summary.local_message =
                "the null refit's end (no step from it lowered the objective)";
            w.fit = ms;
            w.fit.SetFreeValues(w.fit.FromUnit(w.summary.best_unit));
            w.best = null_best;
            w.jacobian.resize(0, 0);
          }
          w.summary.evaluations = both;
        }
        const EffectParameter& q = pr.candidates[cc]->parameters.front();
        const std::string pname = "effect." + c->effect + "." + q.name;
        // A refit that ended at the top of the effect's range, below its
        // bound: the range is where the search stopped, not the data. It is
        // widened (4x, up to the bound) and refitted from the end, while
        // that lowers the objective and ends at the top again (the user
        // workflow's 300 kPa suction against a 200 kPa range).
        std::map<std::string, double> widened = state.widened;
        for (int times = 0; times < 3; ++times) {
          const CalibrationParameter* cp = w.fit.Find(pname);
          if (cp->upper >= q.upper || cp->value < cp->lower + 0.95 * (cp->upper - cp->lower)) break;
          const double top = std::min(q.upper, cp->lower + 4 * (cp->upper - cp->lower));
          std::map<std::string, double> wider = widened;
          wider[pname] = top;
          std::map<std::string, double> start = EndOf(w);
          start[pname] *= (cp->upper - cp->lower) / (top - cp->lower);
          Log("model: " + c->effect + " refit ended at its range's top " + G(cp->upper) + " " +
              q.unit + ": the range widened to " + G(top) + ", refitted from there");
          Refitted again = Refit(ModelSpace(pr, at, e, wider), start);
          const int both = w.summary.evaluations + again.summary.evaluations;
          if (!(again.summary.best_objective < w.summary.best_objective)) {
            w.summary.evaluations = both;
            break;
          }
          w = std::move(again);
          w.summary.evaluations = both;
          widened = std::move(wider);
        }
        const double value = w.fit.Find(pname)->value;
        const double bic_w = located.noise.Bic(w.best.r, k_null + 1);
        Log("model: " + c->effect + " refitted: " + q.name + " = " + G(value) + " " + q.unit +
            ", BIC " + G(bic_w));
        const bool own = w.jacobian.size() > 0;
        const double se =
            own ? RefitStandardError(w, "effect." + c->effect + "." + q.name) : c->estimate_se;
        const std::string se_method = own ? "refit Jacobian" : "linearised at the start";
        tried.push_back({c->effect, value, bic_w, w.summary.evaluations, se, se_method, w.fit});
        if (tried.size() == 1 || bic_w < st.bic_after) {
          st = ModelStep{};
          st.effect = c->effect;
          st.parameter = c->parameter;
          st.unit = c->unit;
          st.value = value;
          st.se = se;
          st.se_method = se_method;
          st.bic_after = bic_w;
          st.evaluations = w.summary.evaluations;
          st.optimizer_message = w.summary.local_message;
          st.fits = w.best.fits;
          ci = cc;
          with = std::move(w);
          with_widened = widened;
        }
      }
      st.bic_before = bic;
      st.bic_null = bic_null;
      st.null_evaluations = null_evaluations;
      st.fits_null = fits_null;
      st.point = with.fit;
      st.null_point = null_point;
      for (const auto& t : tried)
        if (t.effect != st.effect) st.alternatives.push_back(t);
      const ParameterSpace& fit = with.fit;
      const Evaluated& best_eval = with.best;
      const EffectParameter& q = pr.candidates[ci]->parameters.front();
      Refitted better;
      Profile(with, "effect." + st.effect + "." + q.name, null_r, &st, q.upper, &better);
      if (!better.summary.best_unit.empty() &&
          better.summary.best_objective > with.summary.best_objective) {
        // Taken for lying inside the interval, not for its objective: the
        // others there are the profile's first-order guess, so the point is
        // refitted from (a refit stopped short along a curved valley, z
        // -12.8 at it; the profile's run at the score's zero, BIC 32.3
        // against the refit's 21.1 and the null refit's 25.8).
        Log("model: " + st.effect +
            ": the refit's own value is outside its interval; refitted "
            "from the profile's point inside it");
        Refitted again = Refit(better.fit, EndOf(better));
        st.evaluations += again.summary.evaluations;
        Log("model: " + st.effect + " refitted from the profile's point: " + q.name + " = " +
            G(again.fit.Find("effect." + st.effect + "." + q.name)->value) + " " + q.unit +
            ", objective " + G(better.summary.best_objective) + " -> " +
            G(again.summary.best_objective));
        if (again.summary.best_objective < better.summary.best_objective) {
          better = std::move(again);
        }
      }
      if (!better.summary.best_unit.empty()) {
        // The profile found a point below the refit's: the step's estimate,
        // curves and BIC are that point's (its interval is centred there).
        const double before = st.value;
        with = std::move(better);
        st.value = with.fit.Find("effect." + st.effect + "." + q.name)->value;
        st.bic_after = located.noise.Bic(with.best.r, k_null + 1);
        st.fits = with.best.fits;
        st.point = with.fit;
        st.refit_by_profile = true;
        Log("model: the profile found a better point than the refit: " + q.name + " " + G(before) +
            " -> " + G(st.value) + " " + q.unit + ", BIC " + G(st.bic_after));
      }
      if (null_capped && st.bic_after <= std::min(st.bic_before, st.bic_null) - o.min_bic_drop) {
        // The contender had its refit, its probes and its profile; the
        // null refit was stopped by its rounds while still lowering BIC.
        // Before the contender is kept, the null refit is repeated from the
        // contender's end (the free parameters where it left them, the
        // contender off): the same head start, so what is credited to the
        // contender is not the others' extra iterations.
        Log("model: the null refit was cut short by its rounds: refitted from " + st.effect +
            "'s end before it is kept");
        std::map<std::string, double> from = EndOf(with);
        for (auto& [pname, u] : from)
          if (!ns.Find(pname)) u = 0;  // the contender at its neutral value
        null_round("from " + st.effect + "'s end", from);
        null_capped = false;
        st.bic_null = bic_null;
        st.fits_null = fits_null;
        st.null_point = null_point;
      }
      // Kept on positive evidence (Kass & Raftery: a BIC drop of 2 or more)
      // against both the start and the null refit, not on any drop: a refit
      // that only trades one test's misfit for another's moves BIC by a
      // fraction of a unit.
      const bool bic_keeps =
          st.bic_after <= std::min(st.bic_before, st.bic_null) - o.min_bic_drop &&
          st.value > q.neutral;
      // The curves must agree: BIC weighs window means by their noise and can
      // fall while the curves a user checks get worse. With q alone recorded
      // the q curves are the whole evidence and must not get worse on
      // average; with the volume change too, q may pay for a fit of the
      // volume change the effect was found in, so BIC (over both) decides
      // and the disagreement is said, not acted on.
      const bool q_only = pr.volumetric_tests.empty();
      const bool curves_keep = CurvesImprove(res.after, &st);
      const std::string curves = "mean RMSE / peak " + G(100 * st.mean_rmse_relative_before) +
                                 "% -> " + G(100 * st.mean_rmse_relative_after) + "%, worse on " +
                                 std::to_string(st.curves_worse) + " of " +
                                 std::to_string(st.fits.size()) + " curves";
      const bool absence_excluded = AbsenceExcluded(st.interval);
      st.kept = bic_keeps && absence_excluded && (curves_keep || !q_only);
      if (bic_keeps && !absence_excluded)
        st.disagreement = "BIC falls " + G(st.bic_before) + " -> " + G(st.bic_after) +
                          " (the same refit without it: " + G(st.bic_null) + "), but its " +
                          DescribeInterval(st) +
                          "; with the noise measured on so few packings the recordings do not "
                          "establish it; not kept";
      else if (bic_keeps && !curves_keep && !q_only)
        st.disagreement = "the q curves get worse with it (" + curves +
                          ") while BIC over q and the recorded volume change falls " +
                          G(st.bic_before) + " -> " + G(st.bic_after) +
                          ": kept for the volume change, which q alone does not show";
      else if (bic_keeps && !curves_keep)
        st.disagreement = "the window statistic and the curves disagree: BIC " + G(st.bic_before) +
                          " -> " + G(st.bic_after) + " asks for it, but " + curves +
                          ": BIC rewards the noise-weighted windows it improves, the curves "
                          "count every point alike; not kept";
      else if (st.kept && 2 * st.curves_worse > static_cast<int>(st.fits.size()))
        st.disagreement = "most curves get worse with it (" + curves +
                          "): the gain is concentrated on the others";
      Log("model: " + st.effect + " " + q.name + " = " + G(st.value) + " " + q.unit + ", BIC " +
          G(st.bic_before) + " (null refit " + G(st.bic_null) + ") -> " + G(st.bic_after) +
          (st.kept ? " (kept)" : " (not kept)") +
          (st.disagreement.empty() ? "" : "; " + st.disagreement));
      res.steps.push_back(st);
      if (!st.kept) {
        if (unconverged) note_unconverged();
        break;
      }
      const auto fit_names = fit.FreeNames();
      for (size_t j = 0; j < fit_names.size(); ++j)
        state.unit[fit_names[j]] = with.summary.best_unit[j];
      at = fit;
      at.SetFree({});
      state.widened = with_widened;
      r = best_eval.r;
      on.push_back(ci);
      bic = st.bic_after;
      res.after = st.fits;
      res.bic_after = bic;
      // With the model's effects and the kept ones, so that `--params
      // params_after.toml` reruns the refitted model as it is.
      res.params_after = ParamsFromSpace(at);
      res.params_after.effects = EffectsFromSpace(at);
      // The verdict in the order the effects were added (most significant
      // first), at the latest refit's values.
      res.verdict.clear();
      for (size_t k : on) {
        const EffectParameter& qk = pr.candidates[k]->parameters.front();
        res.verdict.push_back(
            {pr.candidates[k]->name,
             {{qk.name, at.Find("effect." + pr.candidates[k]->name + "." + qk.name)->value}}});
      }
      ranking = ScoreCandidates(pr, located, fp, r, on);
    }
    return res;
  }

  // The profile interval of `name` (a free parameter, or a parameter of an
  // effect on in --params) at the calibrated point, as a refitted effect's
  // (Profile): the calibrated point is the best point, the others follow
  // the profiled parameter to first order. An effect parameter's column is
  // one finite difference (free_step of its unit range, on the
  // fingerprints' seed), as the free parameters' are.
  ParameterInterval IntervalAt(const std::string& name) {
    ParameterSpace at = pr.space;
    std::vector<std::string> names = pr.free;
    const bool free = std::find(names.begin(), names.end(), name) != names.end();
    if (!free) names.push_back(name);
    at.SetFree(names);
    std::map<std::string, double> unit = pr.unit;
    {
      const CalibrationParameter* c = at.Find(name);
      ParameterSpace one = pr.space;
      one.SetFree({name});
      unit[name] = one.ToUnit({c->value})[0];
    }
    if (!free) {
      std::vector<double> u = UnitStart(at, unit);
      const double h = u.back() + o.free_step > 1.0 ? -o.free_step : o.free_step;
      u.back() += h;
      ParameterSpace p = at;
      p.SetFreeValues(p.FromUnit(u));
      const Evaluated e = evaluator_.Evaluate({p}, {o.noise_seeds.front()})[0];
      if (!e.ok)
        throw std::runtime_error("the finite difference of " + name +
                                 " for its interval failed: " + e.error);
      state.extra_column[name] = (e.r - located.fingerprint_base_r) / h;
    }
    Refitted w;
    w.fit = at;
    w.summary.best_unit = UnitStart(at, unit);
    w.best = located.base;
    ModelStep st;
    Log("interval: profile of " + name + " at the calibrated point");
    Profile(w, name, Eigen::VectorXd(), &st);
    ParameterInterval iv;
    iv.parameter = name;
    iv.unit = at.Find(name)->unit;
    iv.value = at.Find(name)->value;
    iv.interval = st.interval;
    iv.evaluations = st.interval.evaluations + (free ? 0 : 1);
    return iv;
  }

 private:
  void Log(const std::string& m) const {
    if (log_) log_(m);
  }
  bool flagged_;
  const DiagnosisProblem& pr;
  const LocateResult& located;
  const Fingerprints& fp;
  const DiagnosisOptions& o;
  ResidualEvaluator& evaluator_;
  const DiagnosisLog& log_;
  struct {
    std::map<std::string, double> unit;
    std::map<size_t, Eigen::VectorXd> refit_column;
    // Per unit coordinate (kPa), for a requested interval of a parameter of
    // an effect on in --params (IntervalAt).
    std::map<std::string, Eigen::VectorXd> extra_column;
    // Effect parameters whose range a kept refit widened (ModelSpace).
    std::map<std::string, double> widened;
  } state;
};

}  // namespace

bool AbsenceExcluded(const ProfiledInterval& v) {
  if (v.method.rfind("not bounded", 0) == 0) return false;
  return !(v.method == "profile" && v.open_below);
}

bool CurvesImprove(const std::vector<TestFit>& before, ModelStep* st) {
  if (before.size() != st->fits.size())
    throw std::logic_error("CurvesImprove: " + std::to_string(before.size()) + " tests before, " +
                           std::to_string(st->fits.size()) + " after");
  st->mean_rmse_relative_before = st->mean_rmse_relative_after = 0;
  st->curves_worse = 0;
  const double n = static_cast<double>(std::max<size_t>(before.size(), 1));
  for (size_t t = 0; t < before.size(); ++t) {
    st->mean_rmse_relative_before += before[t].rmse_relative / n;
    st->mean_rmse_relative_after += st->fits[t].rmse_relative / n;
    st->curves_worse += st->fits[t].rmse_relative > before[t].rmse_relative;
  }
  return st->mean_rmse_relative_after <= st->mean_rmse_relative_before;
}

ModelResult ModelMissing(const DiagnosisProblem& problem, const LocateResult& located,
                         const Fingerprints& fingerprints,
                         const std::vector<CandidateScore>& ranking, ResidualEvaluator& evaluator,
                         const DiagnosisLog& log, bool flagged) {
  ModelStepper m(problem, located, fingerprints, evaluator, log, flagged);
  return m.Run(ranking);
}

std::vector<ParameterInterval> IntervalsAt(const DiagnosisProblem& problem,
                                           const LocateResult& located,
                                           const Fingerprints& fingerprints,
                                           ResidualEvaluator& evaluator, const DiagnosisLog& log) {
  ModelStepper m(problem, located, fingerprints, evaluator, log, false);
  std::vector<ParameterInterval> out;
  for (const auto& name : problem.options.intervals) out.push_back(m.IntervalAt(name));
  return out;
}

}  // namespace demcal
