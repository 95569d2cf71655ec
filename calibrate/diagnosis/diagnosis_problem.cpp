#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "calibrate/diagnosis/next_test.h"
#include "calibrate/omitted_effect_score.h"
#include "diagnosis_steps.h"
#include "objectives/curve_metrics.h"
#include "objectives/hold_out.h"
#include "objectives/number_text.h"

namespace demcal {

bool DiagnosisOptions::IsValid(std::string* error) const {
  auto fail = [&](const std::string& m) {
    if (error) *error = m;
    return false;
  };
  if (!(scale >= 1)) return fail("scale must be at least 1 (1 = the seed study's particle sizes)");
  if (!(strain > 0 && strain <= 0.3)) return fail("strain must be in (0, 0.3]");
  if (!(loading_ramp_strain >= 0 && loading_ramp_strain < 0.5 * strain))
    return fail("loading_ramp_strain must be in [0, half of strain); a fraction, 0.002 = 0.2%");
  if (packing_seeds.empty()) return fail("give at least one packing seed");
  if (noise_seeds.size() < 3)
    return fail(
        "give at least three noise seeds (other packings: the first carries the fingerprints, "
        "the others measure the noise floor)");
  for (uint64_t s : noise_seeds)
    if (std::find(packing_seeds.begin(), packing_seeds.end(), s) != packing_seeds.end())
      return fail("noise seed " + std::to_string(s) +
                  " is also a packing seed; the noise floor needs other packings");
  if (!(fingerprint_scale == 0 || fingerprint_scale >= scale))
    return fail("fingerprint_scale = " + ExactNumber(fingerprint_scale) +
                " is finer than scale = " + ExactNumber(scale) +
                ": the fingerprints come from cheaper runs, at a coarser (larger) scale, or 0 "
                "for the diagnosis' own");
  if (!fingerprint_seeds.empty() && fingerprint_scale == 0)
    return fail(
        "fingerprint_seeds needs fingerprint_scale: at the diagnosis' own scale the "
        "fingerprints are on the first noise seed");
  for (const auto& e : effects)
    if (!FindEffect(e)) {
      std::string known;
      for (const auto& d : EffectTable()) known += (known.empty() ? "" : ", ") + d.name;
      return fail("unknown effect '" + e + "'; known effects: " + known + " (demcal effects)");
    }
  for (const auto& f : free) {
    CalibrationParameter c;
    if (!LookupParameter(f, &c) || f.rfind("effect.", 0) == 0)
      return fail("unknown free parameter '" + f +
                  "'; use clay.*, geogrid.* or interface.grid_soil_friction names");
  }
  if (grid_points < 4) return fail("grid_points must be at least 4");
  if (!(free_step > 0 && free_step <= 0.25)) return fail("free_step must be in (0, 0.25]");
  if (!(alpha > 0 && alpha < 0.5)) return fail("alpha must be in (0, 0.5)");
  if (!(detection_power > 0.5 && detection_power < 1))
    return fail("detection_power must be in (0.5, 1)");
  if (max_effects < 0 || max_effects > 4) return fail("max_effects must be 0 to 4");
  if (refit_candidates < 1 || refit_candidates > 8)
    return fail("refit_candidates = " + std::to_string(refit_candidates) +
                " must be 1 (the best-ranked candidate only) to 8");
  if (flagged_refit_candidates < 0 || flagged_refit_candidates > 8)
    return fail("flagged_refit_candidates must be 0 (as refit_candidates) to 8");
  if (ceres_iterations < 1) return fail("ceres_iterations must be at least 1");
  if (null_refit_rounds < 1 || null_refit_rounds > 10)
    return fail("null_refit_rounds must be 1 to 10");
  if (polish_iterations < 0) return fail("polish_iterations must be 0 (no polish) or more");
  if (profile_points < 0 || profile_points > 50)
    return fail("profile_points must be 0 (no profile) to 50");
  if (profile_refits < 0 || profile_refits > 10)
    return fail("profile_refits must be 0 (the others' first-order move only) to 10");
  if (!(interval_level > 0.5 && interval_level < 1))
    return fail("interval_level must be in (0.5, 1), e.g. 0.95");
  if (!(min_signal_to_chaos >= 0)) return fail("min_signal_to_chaos must be 0 (no screen) or more");
  if (!(prescreen_signal_to_chaos >= 0))
    return fail("prescreen_signal_to_chaos must be 0 (no pre-screen) or more");
  if (recording_replicates < 1) return fail("recording_replicates must be at least 1");
  if (reveal_candidates < 0 || reveal_candidates > 8)
    return fail("reveal_candidates must be 0 (none) to 8");
  for (const auto& h : hold_out) try {
      ParseHoldOutOrThrow(h);
    } catch (const std::invalid_argument& e) {
      return fail(e.what());
    }
  for (const auto& k : next_tests)
    if (std::find(NextTestKinds().begin(), NextTestKinds().end(), k) == NextTestKinds().end()) {
      std::string known;
      for (const auto& n : NextTestKinds()) known += (known.empty() ? "" : ", ") + n;
      return fail("unknown next test '" + k + "'; known: " + known +
                  " (or none, for no recommendation)");
    }
  return true;
}

std::vector<std::string> DefaultDiagnosisFree(const LabData& lab) {
  std::vector<std::string> f = {"clay.friction", "clay.effective_modulus",
                                "clay.bond_effective_modulus", "clay.bond_tensile_strength",
                                "clay.bond_cohesion"};
  if (std::any_of(lab.tests.begin(), lab.tests.end(), [](const auto& t) { return t.layers > 0; }))
    f.push_back("interface.grid_soil_friction");
  return f;
}

std::vector<int> WindowOfPoints(const TestFit& f) {
  const size_t kmax = std::max_element(f.lab.begin(), f.lab.end()) - f.lab.begin();
  const double ep = std::max(f.grid[kmax], 1e-6);
  std::vector<int> w;
  for (double e : f.grid)
    w.push_back(e <= 0.25 * ep ? 0 : e <= 0.8 * ep ? 1 : e <= 1.2 * ep ? 2 : 3);
  return w;
}

// var(y[j+1] - 2 y[j] + y[j-1]) = 6 s^2 for white noise of s.d. s on a
// smooth curve.
double WhiteVariance(const std::vector<double>& y) {
  if (y.size() < 5) return 0;
  double sum = 0;
  for (size_t j = 1; j + 1 < y.size(); ++j) {
    const double d = y[j + 1] - 2 * y[j] + y[j - 1];
    sum += d * d;
  }
  return sum / (y.size() - 2) / 6.0;
}

std::vector<double> NoiseModel::CellMeans(const Eigen::VectorXd& v) const {
  std::vector<double> m(cells.size(), 0);
  for (size_t c = 0; c < cells.size(); ++c) {
    for (int k : cells[c].points) m[c] += v[k];
    m[c] /= cells[c].points.size();
  }
  return m;
}

std::vector<double> NoiseModel::CellNoise() const {
  std::vector<std::vector<double>> mn;
  for (const auto& d : realisations) mn.push_back(CellMeans(d));
  std::vector<double> sd(cells.size(), 0);
  for (size_t c = 0; c < cells.size(); ++c) {
    double var = white_kpa2[cells[c].points.front()] / cells[c].points.size();
    for (const auto& v : mn) var += v[c] * v[c] / mn.size();
    sd[c] = std::sqrt(var);
  }
  return sd;
}

// On the whitened window means: the same weighting as the refit's
// objective, with windows (not strongly correlated points) as the
// observations.
double NoiseModel::Bic(const Eigen::VectorXd& r, int k) const {
  double rss = 0;
  for (double m : CellMeans(r.cwiseProduct(weight))) rss += m * m;
  return GaussianBic(rss, static_cast<int>(cells.size()), k);
}

std::vector<Eigen::VectorXd> NoiseModel::WhitenedIndependent() const {
  std::vector<Eigen::VectorXd> nw;
  for (size_t k = 1; k < realisations.size(); ++k)
    nw.push_back(realisations[k].cwiseProduct(weight));
  return nw;
}

Eigen::VectorXd NoiseModel::WhiteWhitened() const {
  return white_kpa2.cwiseProduct(weight).cwiseProduct(weight);
}

namespace {

void CheckRunnable(const LabData& lab) {
  if (lab.tests.empty())
    throw std::invalid_argument("the lab data " + lab.source + " has no tests");
  for (const auto& t : lab.tests) {
    const std::string where = lab.source + ":" + std::to_string(t.first_line) +
                              " (sigma3 = " + ExactNumber(t.sigma3_kpa) +
                              " kPa, layers = " + std::to_string(t.layers) + ")";
    if (!(t.sigma3_kpa > 0))
      throw std::invalid_argument("the model cannot run the test at " + where +
                                  ": the confining pressure must be positive");
    if (t.layers < 0 || t.layers > 10)
      throw std::invalid_argument("the model cannot run the test at " + where +
                                  ": the specimen holds 0 to 10 geogrid layers");
    if (t.axial_strain.size() < 4 || t.axial_strain.back() < 0.01)
      throw std::invalid_argument("the test at " + where +
                                  " records too little of the curve (4 points and 1% axial "
                                  "strain at least) to locate a mismatch");
  }
}

// The pre-screen's tests: every test at the middle recorded sigma3 (the
// upper middle of an even count, the cheaper runs). None when there is
// only one sigma3 (the pre-screen would be the whole run) or no screen.
void ChoosePrescreenTests(DiagnosisProblem* p) {
  const DiagnosisOptions& o = p->options;
  const LabData& lab = *p->lab;
  if (!(o.prescreen_signal_to_chaos > 0) || !(o.min_signal_to_chaos > 0)) return;
  std::vector<double> s3;
  for (const auto& t : lab.tests) s3.push_back(t.sigma3_kpa);
  std::sort(s3.begin(), s3.end());
  s3.erase(std::unique(s3.begin(), s3.end()), s3.end());
  if (s3.size() < 2) return;
  const double mid = s3[s3.size() / 2];
  p->screen_lab = lab;
  p->screen_lab.tests.clear();
  for (size_t t = 0; t < lab.tests.size(); ++t)
    if (lab.tests[t].sigma3_kpa == mid) {
      p->screen_tests.push_back(t);
      p->screen_lab.tests.push_back(lab.tests[t]);
    }
}

}  // namespace

DiagnosisProblem PrepareDiagnosis(const LabData& lab, const ModelParameters& params,
                                  const DiagnosisOptions& o) {
  std::string err;
  if (!o.IsValid(&err)) throw std::invalid_argument("diagnose: " + err);
  CheckRunnable(lab);
  DiagnosisProblem p;
  p.lab = &lab;
  p.options = o;
  p.params = params;
  if (o.use_volumetric)
    for (size_t t = 0; t < lab.tests.size(); ++t)
      if (!lab.tests[t].volumetric_strain.empty() &&
          lab.tests[t].volumetric_strain.size() == lab.tests[t].axial_strain.size())
        p.volumetric_tests.push_back(t);
  p.space = DefaultParameterSpace();
  SpaceFromParams(params, &p.space);
  if (!p.space.IsValid(&err))
    throw std::invalid_argument("the params file does not fit the calibration's space: " + err);
  {
    // Work in the optimiser's unit coordinates from the start: the model
    // is evaluated at FromUnit(u0), so the model step's Ceres start point
    // and its first Jacobian are the very runs made here (journal hits).
    // Pinned, u0 maps back to the file's values exactly, not one ulp off:
    // the locate step's runs are then the calibration's own runs, which
    // its journal serves (--reuse-runs).
    ParameterSpace fs = p.space;
    fs.SetFree(o.free.empty() ? DefaultDiagnosisFree(lab) : o.free);
    fs.PinFreeValues();
    p.free = fs.FreeNames();
    const std::vector<double> u0 = fs.ToUnit(fs.FreeValues());
    fs.SetFreeValues(fs.FromUnit(u0));
    fs.SetFree({});
    p.space = fs;
    for (size_t j = 0; j < p.free.size(); ++j) p.unit[p.free[j]] = u0[j];
  }
  // Effects the params file switches on are part of the model, not
  // candidates (a fingerprint is a step from the neutral value).
  for (const EffectRequest& r : params.effects) p.model_effects.push_back(r.name);
  auto in_model = [&](const std::string& n) {
    return std::find(p.model_effects.begin(), p.model_effects.end(), n) != p.model_effects.end();
  };
  for (const auto& n : o.effects)
    if (in_model(n))
      throw std::invalid_argument("diagnose: effect '" + n +
                                  "' is already on in the params file ([effects." + n +
                                  "]); drop it from --effects or from the file");
  for (const auto& e : EffectTable())
    if ((o.effects.empty() && !in_model(e.name)) ||
        std::find(o.effects.begin(), o.effects.end(), e.name) != o.effects.end())
      p.candidates.push_back(&e);
  // An interval is the profile of a parameter the recordings are fitted
  // with: a free one, or one of an effect the params file switches on.
  for (const auto& name : o.intervals) {
    if (std::find(p.free.begin(), p.free.end(), name) != p.free.end()) continue;
    std::string free_list;
    for (const auto& f : p.free) free_list += (free_list.empty() ? "" : ", ") + f;
    const std::string why = "diagnose: --interval " + name +
                            ": not a free parameter of this diagnosis (" + free_list +
                            ") nor a parameter of an effect on in the params file";
    if (name.rfind("effect.", 0) != 0) {
      CalibrationParameter c;
      throw std::invalid_argument(why + (LookupParameter(name, &c)
                                             ? "; add it to --free to have its interval"
                                             : "; no parameter of that name (demcal effects "
                                               "lists the effects' parameters)"));
    }
    const std::string rest = name.substr(7);
    const std::string effect = rest.substr(0, rest.find('.'));
    const EffectDefinition* d = FindEffect(effect);
    if (!d)
      throw std::invalid_argument(why + "; '" + effect +
                                  "' is not an effect (demcal effects lists them)");
    bool known = false;
    for (const auto& q : d->parameters) known = known || name == "effect." + effect + "." + q.name;
    if (!known)
      throw std::invalid_argument(why + "; " + effect + " has no parameter '" +
                                  rest.substr(rest.find('.') + 1) + "' (its first is " +
                                  d->parameters.front().name + ")");
    if (!in_model(effect))
      throw std::invalid_argument(why + "; " + effect + " is off in " +
                                  "the params file: switch it on there ([effects." + effect +
                                  "]), or test it as a candidate (--effects " + effect +
                                  "), whose refit reports its interval");
  }
  p.settings = {o.scale, o.strain, o.inertial_number, params.clay, o.loading_ramp_strain};
  ChoosePrescreenTests(&p);
  if (!o.hold_out.empty()) {
    if (!o.use_volumetric &&
        std::find(o.hold_out.begin(), o.hold_out.end(), "volumetric") != o.hold_out.end())
      throw std::invalid_argument(
          "diagnose: --hold-out volumetric with --no-volumetric: the volume change is not "
          "compared at all");
    try {
      const HeldOut h = ResolveHoldOut(lab, o.hold_out);
      p.held_tests = h.tests;
      p.held_volumetric = h.volumetric;
    } catch (const std::invalid_argument& e) {
      throw std::invalid_argument(std::string("diagnose: ") + e.what());
    }
  }
  return p;
}

std::vector<bool> HeldRows(const DiagnosisProblem& p, const NoiseModel& nm) {
  std::vector<bool> held(static_cast<size_t>(nm.weight.size()), false);
  for (const ResidualCell& c : nm.cells)
    if ((c.volumetric && p.held_volumetric) || p.held_tests.at(c.test))
      for (int k : c.points) held[k] = true;
  return held;
}

void DescribeHoldOut(const DiagnosisProblem& p, std::vector<std::string>* fitted,
                     std::vector<std::string>* held) {
  if (!p.cross_validated()) return;
  for (size_t t = 0; t < p.lab->tests.size(); ++t) {
    const TriaxialRecord& r = p.lab->tests[t];
    const std::string test = HeldOutTestName(r) + ": ";
    const bool vol = std::find(p.volumetric_tests.begin(), p.volumetric_tests.end(), t) !=
                     p.volumetric_tests.end();
    if (p.held_tests[t]) {
      held->push_back(test + (vol ? "q, volume change" : "q"));
      continue;
    }
    fitted->push_back(test + (vol && !p.held_volumetric ? "q, volume change" : "q"));
    if (vol && p.held_volumetric) held->push_back(test + "volume change");
  }
}

std::vector<Evaluated> ResidualEvaluator::Evaluate(const std::vector<ParameterSpace>& pts,
                                                   const std::vector<uint64_t>& seeds) {
  return EvaluateOn(pts, std::vector<const LabData*>(pts.size(), p_.lab), seeds);
}

std::vector<Evaluated> ResidualEvaluator::EvaluateOn(const std::vector<ParameterSpace>& pts,
                                                     const std::vector<const LabData*>& labs,
                                                     const std::vector<uint64_t>& seeds) {
  std::vector<DemRequest> rq;
  std::vector<size_t> first;  // point i's runs start at first[i]
  for (size_t i = 0; i < pts.size(); ++i) {
    first.push_back(rq.size());
    for (auto& r : TestRequests(*labs[i], seeds, ParamsFromSpace(pts[i]), EffectsFromSpace(pts[i]),
                                p_.settings))
      rq.push_back(r);
  }
  first.push_back(rq.size());
  const auto runs = model_.Run(rq);
  std::vector<Evaluated> out(pts.size());
  for (size_t i = 0; i < pts.size(); ++i)
    out[i] = ResidualsOf(
        p_, *labs[i], std::vector<DemResult>(runs.begin() + first[i], runs.begin() + first[i + 1]),
        seeds.size());
  evaluations_ += static_cast<int>(pts.size());
  return out;
}

Evaluated ResidualsOf(const DiagnosisProblem& p, const LabData& on,
                      const std::vector<DemResult>& runs, size_t seeds) {
  Evaluated e;
  e.error = FirstRunError(runs.begin(), runs.end());
  e.ok = e.error.empty();
  if (!e.ok) return e;
  ObjectiveOptions oo;
  oo.grid_points = p.options.grid_points;
  try {
    e.fits = CompareCurves(on, MeanCurves(on, runs, seeds), oo).tests;
  } catch (const std::exception& ex) {
    e.ok = false;
    e.error = ex.what();
    return e;
  }
  if (&on != p.lab) return e;
  std::vector<double> r;
  for (const auto& f : e.fits)
    for (size_t k = 0; k < f.grid.size(); ++k) r.push_back(f.sim[k] - f.lab[k]);
  // Then the volumetric blocks, after all of q's (so q's offsets stay).
  for (size_t t : p.volumetric_tests) {
    const TestFit& f = e.fits[t];
    const TriaxialRecord& rec = on.tests[t];
    if (f.sim_volumetric.size() != f.grid.size()) {
      e.ok = false;
      e.error =
          "a run has no volumetric strain (a journal of an older demcal?); choose "
          "another --out";
      return e;
    }
    for (size_t k = 0; k < f.grid.size(); ++k)
      r.push_back(
          kVolumetricUnit *
          (f.sim_volumetric[k] - Interpolate(rec.axial_strain, rec.volumetric_strain, f.grid[k])));
  }
  e.r = Eigen::Map<Eigen::VectorXd>(r.data(), static_cast<Eigen::Index>(r.size()));
  return e;
}

// Each effect's range [neutral, min(upper, typical / free_step)], so that
// a step of free_step from neutral is the fingerprint's point (typical)
// unless the physical bound caps the range; the fingerprint's unit step is
// then larger (Fingerprints::unit_step). A top in `widened` (by parameter
// name) replaces the range's, up to the bound.
ParameterSpace ModelSpace(const DiagnosisProblem& p, const ParameterSpace& at,
                          const std::vector<const EffectDefinition*>& effects,
                          const std::map<std::string, double>& widened) {
  ParameterSpace s = at;
  std::vector<std::string> names = p.free;
  for (const auto* e : effects) {
    const EffectParameter& q = e->parameters.front();
    CalibrationParameter* c = s.Find("effect." + e->name + "." + q.name);
    c->lower = q.neutral;
    c->upper = std::min(q.upper, q.neutral + q.typical / p.options.free_step);
    if (const auto it = widened.find(c->name); it != widened.end())
      c->upper = std::clamp(it->second, c->upper, q.upper);
    c->log_scale = false;
    c->value = std::clamp(c->value, c->lower, c->upper);
    names.push_back(c->name);
  }
  s.SetFree(names);
  return s;
}

std::vector<double> UnitStart(const ParameterSpace& s, const std::map<std::string, double>& unit) {
  std::vector<double> u;
  for (const auto& n : s.FreeNames()) {
    const auto it = unit.find(n);
    u.push_back(it != unit.end() ? it->second : 0.0);
  }
  return u;
}

}  // namespace demcal
