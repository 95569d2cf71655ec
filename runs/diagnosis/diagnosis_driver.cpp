#include "diagnosis_driver.h"

#include <fmt/format.h>

#include <Eigen/Dense>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <map>
#include <memory>
#include <set>
#include <stdexcept>

#include "boundary_fingerprint.h"
#include "calibrate/omitted_effect_score.h"
#include "calibrate/optimizer.h"
#include "objectives/curve_metrics.h"
#include "runs/calibration/calibration_driver.h"
#include "runs/calibration/calibration_runs.h"
#include "runs/campaign/append_journal.h"
#include "runs/diagnosis/diagnosis_report.h"

namespace demcal {

bool DiagnosisOptions::IsValid(std::string* error) const {
  auto fail = [&](const std::string& m) {
    if (error) *error = m;
    return false;
  };
  if (!(scale >= 1)) return fail("scale must be at least 1 (1 = the seed study's particle sizes)");
  if (!(strain > 0 && strain <= 0.3)) return fail("strain must be in (0, 0.3]");
  if (packing_seeds.empty()) return fail("give at least one packing seed");
  if (noise_seeds.size() < 3)
    return fail(
        "give at least three noise seeds (other packings: the first carries the fingerprints, "
        "the others measure the noise floor)");
  for (uint64_t s : noise_seeds)
    if (std::find(packing_seeds.begin(), packing_seeds.end(), s) != packing_seeds.end())
      return fail("noise seed " + std::to_string(s) +
                  " is also a packing seed; the noise floor needs other packings");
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
  if (max_effects < 0 || max_effects > 4) return fail("max_effects must be 0 to 4");
  if (refit_candidates < 1 || refit_candidates > 8)
    return fail("refit_candidates = " + std::to_string(refit_candidates) +
                " must be 1 (the best-ranked candidate only) to 8");
  if (ceres_iterations < 1) return fail("ceres_iterations must be at least 1");
  if (polish_iterations < 0) return fail("polish_iterations must be 0 (no polish) or more");
  if (!(min_signal_to_chaos >= 0)) return fail("min_signal_to_chaos must be 0 (no screen) or more");
  if (!(prescreen_signal_to_chaos >= 0))
    return fail("prescreen_signal_to_chaos must be 0 (no pre-screen) or more");
  if (recording_replicates < 1) return fail("recording_replicates must be at least 1");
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

namespace {

std::string G(double v) { return fmt::format("{:.3g}", v); }

double Since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

// The recording's white scatter: the variance of its second differences,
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
double LabWhiteVariance(const TriaxialRecord& t) { return WhiteVariance(t.deviator_stress_kpa); }

// Volumetric-strain residuals are in units of 1e-3, so their sizes read
// like the kPa of q's in the tables (whitening makes the unit irrelevant to
// the statistics).
constexpr double kVolumetricUnit = 1e3;

const char* kWindows[] = {"initial", "pre-peak", "peak", "post-peak"};

// Window of every grid point of a test, from the recorded peak strain ep:
// initial <= 0.25 ep < pre-peak <= 0.8 ep < peak <= 1.2 ep < post-peak.
std::vector<int> WindowOfPoints(const TestFit& f) {
  const size_t kmax = std::max_element(f.lab.begin(), f.lab.end()) - f.lab.begin();
  const double ep = std::max(f.grid[kmax], 1e-6);
  std::vector<int> w;
  for (double e : f.grid)
    w.push_back(e <= 0.25 * ep ? 0 : e <= 0.8 * ep ? 1 : e <= 1.2 * ep ? 2 : 3);
  return w;
}

struct Evaluated {
  bool ok = false;
  std::string error;
  std::vector<TestFit> fits;
  Eigen::VectorXd r;  // kPa, simulation - recording, test-major
};

class Diagnosis {
 public:
  Diagnosis(const LabData& lab, const ParamsFile& params, const DiagnosisOptions& o)
      : lab_(lab), o_(o), t0_(std::chrono::steady_clock::now()) {
    std::string err;
    if (!o.IsValid(&err)) throw std::invalid_argument("diagnose: " + err);
    CheckRunnable();
    if (o.use_volumetric)
      for (size_t t = 0; t < lab.tests.size(); ++t)
        if (!lab.tests[t].volumetric_strain.empty() &&
            lab.tests[t].volumetric_strain.size() == lab.tests[t].axial_strain.size())
          volumetric_tests_.push_back(t);
    space_ = DefaultParameterSpace();
    SpaceFromParams(params, &space_);
    if (!space_.IsValid(&err))
      throw std::invalid_argument("the params file does not fit the calibration's space: " + err);
    {
      // Work in the optimiser's unit coordinates from the start: the model
      // is evaluated at FromUnit(u0), so the model step's Ceres start point
      // and its first Jacobian are the very runs made here (journal hits).
      // Pinned, u0 maps back to the file's values exactly, not one ulp off:
      // the locate step's runs are then the calibration's own runs, which
      // its journal serves (--reuse-runs).
      ParameterSpace fs = space_;
      fs.SetFree(o.free.empty() ? DefaultDiagnosisFree(lab) : o.free);
      fs.PinFreeValues();
      free_ = fs.FreeNames();
      const std::vector<double> u0 = fs.ToUnit(fs.FreeValues());
      fs.SetFreeValues(fs.FromUnit(u0));
      fs.SetFree({});
      space_ = fs;
      for (size_t j = 0; j < free_.size(); ++j) unit_[free_[j]] = u0[j];
    }
    // Effects the params file switches on are part of the model, not
    // candidates (a fingerprint is a step from the neutral value).
    for (const EffectRequest& r : params.effects) s_.model_effects.push_back(r.name);
    auto in_model = [&](const std::string& n) {
      return std::find(s_.model_effects.begin(), s_.model_effects.end(), n) !=
             s_.model_effects.end();
    };
    for (const auto& n : o.effects)
      if (in_model(n))
        throw std::invalid_argument("diagnose: effect '" + n +
                                    "' is already on in the params file ([effects." + n +
                                    "]); drop it from --effects or from the file");
    for (const auto& e : EffectTable())
      if ((o.effects.empty() && !in_model(e.name)) ||
          std::find(o.effects.begin(), o.effects.end(), e.name) != o.effects.end())
        candidates_.push_back(&e);
    settings_ = {o.scale, o.strain, o.inertial_number, params.clay};
    ChoosePrescreenTests();
    std::filesystem::create_directories(o.out_dir);
    std::string describe = "diagnosis v1\n";
    describe += "scale=" + ExactNumber(o.scale) + "\nstrain=" + ExactNumber(o.strain) +
                "\nI=" + ExactNumber(o.inertial_number) + "\n";
    runner_ = std::make_unique<CalibrationRunner>(o.out_dir + "/journal.csv",
                                                  TextHash(describe + o.data_identity), o.resume,
                                                  o.cache_dir, o.workers, 1, o.retry_failed);
    runner_->set_verbose(!o.quiet);
    for (const std::string& j : o.reuse_journals) {
      const size_t n = runner_->ImportRuns(j);
      Log(fmt::format(
          "reusing the finished runs of {} where they are this diagnosis's ({} offered)", j, n));
    }
    s_.free = free_;
    for (const auto* c : candidates_) s_.candidates.push_back(c->name);
    s_.params_before = params;
  }

  DiagnosisSummary Run() {
    Locate();
    Name();
    Model();
    s_.dem_runs = runner_->stats().dem_runs;
    s_.journal_hits = runner_->stats().journal_hits;
    s_.imported_runs = runner_->stats().imported_runs;
    s_.wall_time_s = Since(t0_);
    WriteDiagnosisReport(lab_, o_, s_, o_.out_dir, o_.report);
    return s_;
  }

 private:
  void Log(const std::string& m) const {
    if (!o_.quiet) std::fprintf(stderr, "[%7.1f s] diagnose: %s\n", Since(t0_), m.c_str());
  }

  void CheckRunnable() const {
    if (lab_.tests.empty())
      throw std::invalid_argument("the lab data " + lab_.source + " has no tests");
    for (const auto& t : lab_.tests) {
      const std::string where = lab_.source + ":" + std::to_string(t.first_line) +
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
  void ChoosePrescreenTests() {
    if (!(o_.prescreen_signal_to_chaos > 0) || !(o_.min_signal_to_chaos > 0)) return;
    std::vector<double> s3;
    for (const auto& t : lab_.tests) s3.push_back(t.sigma3_kpa);
    std::sort(s3.begin(), s3.end());
    s3.erase(std::unique(s3.begin(), s3.end()), s3.end());
    if (s3.size() < 2) return;
    const double mid = s3[s3.size() / 2];
    screen_lab_ = lab_;
    screen_lab_.tests.clear();
    for (size_t t = 0; t < lab_.tests.size(); ++t)
      if (lab_.tests[t].sigma3_kpa == mid) {
        screen_tests_.push_back(t);
        screen_lab_.tests.push_back(lab_.tests[t]);
      }
  }

  // Whether candidate e is pre-screened: it must act on some pre-screen
  // test (a geogrid-only effect on plain tests would read as nothing).
  bool Prescreened(const EffectDefinition& e) const {
    if (screen_tests_.empty()) return false;
    if (!e.geogrid_only) return true;
    for (size_t t : screen_tests_)
      if (lab_.tests[t].layers > 0) return true;
    return false;
  }

  // Rms over the pre-screen's tests of a's curves minus the fingerprint
  // seed's base curves (q, and εv x 1e3 where it is compared): the lab
  // cancels, so this is the rms of the residual change there. `a` holds the
  // fits of the pre-screen's tests (a_subset) or of all tests.
  double PrescreenRms(const std::vector<TestFit>& a, bool a_subset) const {
    double sum = 0;
    size_t n = 0;
    for (size_t i = 0; i < screen_tests_.size(); ++i) {
      const size_t t = screen_tests_[i];
      const TestFit& fa = a.at(a_subset ? i : t);
      const TestFit& fb = fingerprint_base_fits_.at(t);
      for (size_t k = 0; k < fb.sim.size(); ++k, ++n)
        sum += (fa.sim[k] - fb.sim[k]) * (fa.sim[k] - fb.sim[k]);
      if (std::find(volumetric_tests_.begin(), volumetric_tests_.end(), t) !=
              volumetric_tests_.end() &&
          fa.sim_volumetric.size() == fb.sim_volumetric.size())
        for (size_t k = 0; k < fb.sim_volumetric.size(); ++k, ++n)
          sum += kVolumetricUnit * kVolumetricUnit * (fa.sim_volumetric[k] - fb.sim_volumetric[k]) *
                 (fa.sim_volumetric[k] - fb.sim_volumetric[k]);
    }
    return n ? std::sqrt(sum / n) : 0.0;
  }

  // Evaluates points (full parameter spaces) on `seeds`, in one batch.
  std::vector<Evaluated> Evaluate(const std::vector<ParameterSpace>& pts,
                                  const std::vector<uint64_t>& seeds) {
    return EvaluateOn(pts, std::vector<const LabData*>(pts.size(), &lab_), seeds);
  }

  // As Evaluate, point i on the tests of labs[i] (lab_ or a subset of its
  // tests, e.g. the pre-screen's), in one batch. Residual vectors only for
  // points on lab_; the others come back with their fits.
  std::vector<Evaluated> EvaluateOn(const std::vector<ParameterSpace>& pts,
                                    const std::vector<const LabData*>& labs,
                                    const std::vector<uint64_t>& seeds) {
    std::vector<DemRequest> rq;
    std::vector<size_t> first;  // point i's runs start at first[i]
    for (size_t i = 0; i < pts.size(); ++i) {
      first.push_back(rq.size());
      for (auto& r : TestRequests(*labs[i], seeds, ParamsFromSpace(pts[i]),
                                  EffectsFromSpace(pts[i]), settings_))
        rq.push_back(r);
    }
    first.push_back(rq.size());
    const auto runs = runner_->Run(rq);
    std::vector<Evaluated> out(pts.size());
    ObjectiveOptions oo;
    oo.grid_points = o_.grid_points;
    for (size_t i = 0; i < pts.size(); ++i) {
      std::vector<DemResult> mine(runs.begin() + first[i], runs.begin() + first[i + 1]);
      Evaluated& e = out[i];
      e.error = FirstRunError(mine.begin(), mine.end());
      e.ok = e.error.empty();
      if (!e.ok) continue;
      try {
        e.fits = CompareCurves(*labs[i], MeanCurves(*labs[i], mine, seeds.size()), oo).tests;
      } catch (const std::exception& ex) {
        e.ok = false;
        e.error = ex.what();
        continue;
      }
      if (labs[i] != &lab_) continue;
      std::vector<double> r;
      for (const auto& f : e.fits)
        for (size_t k = 0; k < f.grid.size(); ++k) r.push_back(f.sim[k] - f.lab[k]);
      // Then the volumetric blocks, after all of q's (so q's offsets stay).
      for (size_t t : volumetric_tests_) {
        const TestFit& f = e.fits[t];
        const TriaxialRecord& rec = lab_.tests[t];
        if (f.sim_volumetric.size() != f.grid.size()) {
          e.ok = false;
          e.error =
              "a run has no volumetric strain (a journal of an older demcal?); choose "
              "another --out";
          break;
        }
        for (size_t k = 0; k < f.grid.size(); ++k)
          r.push_back(kVolumetricUnit *
                      (f.sim_volumetric[k] -
                       Interpolate(rec.axial_strain, rec.volumetric_strain, f.grid[k])));
      }
      if (!e.ok) continue;
      e.r = Eigen::Map<Eigen::VectorXd>(r.data(), r.size());
    }
    s_.evaluations += static_cast<int>(pts.size());
    return out;
  }

  // Per-cell mean of a residual-like vector (kPa).
  std::vector<double> CellMeans(const Eigen::VectorXd& v) const {
    std::vector<double> m(cells_.size(), 0);
    for (size_t c = 0; c < cells_.size(); ++c) {
      for (int k : cells_[c].points) m[c] += v[k];
      m[c] /= cells_[c].points.size();
    }
    return m;
  }

  // On the whitened window means: the same weighting as the refit's
  // objective, with windows (not strongly correlated points) as the
  // observations.
  double Bic(const Eigen::VectorXd& r, int k) const {
    double rss = 0;
    for (double m : CellMeans(r.cwiseProduct(weight_))) rss += m * m;
    return GaussianBic(rss, static_cast<int>(cells_.size()), k);
  }

  // Weights (point noise: the reruns' realisations plus the recording's
  // white scatter and a floor) and the strain-window cells of test t's
  // block at offset k0; returns the block's mean noise s.d.
  double AddBlock(size_t t, double white, double floor, Eigen::Index k0, bool volumetric) {
    const TestFit& f = base_.fits[t];
    double mean_sd = 0;
    for (size_t k = 0; k < f.grid.size(); ++k) {
      double var = white + floor * floor;
      for (const auto& d : noise_kpa_) var += d[k0 + k] * d[k0 + k] / noise_kpa_.size();
      // A recording without scatter and a noiseless model (identical
      // reruns) would leave no variance: keep the point out then.
      weight_[k0 + k] = var > 0 ? 1 / std::sqrt(var) : 0.0;
      white_kpa2_[k0 + k] = white + floor * floor;
      mean_sd += std::sqrt(var) / f.grid.size();
    }
    const std::vector<int> win = WindowOfPoints(f);
    for (int w = 0; w < 4; ++w) {
      Cell c;
      c.test = t;
      c.window = w;
      c.offset = k0;
      c.volumetric = volumetric;
      for (size_t k = 0; k < f.grid.size(); ++k)
        if (win[k] == w) c.points.push_back(static_cast<int>(k0 + k));
      if (!c.points.empty()) cells_.push_back(c);
    }
    return mean_sd;
  }

  // 1. The model's residuals, the noise floor, the located windows.
  void Locate() {
    Log("locate: " + std::to_string(lab_.tests.size()) + " recorded tests, " +
        std::to_string(o_.packing_seeds.size()) + " packing seed(s) + " +
        std::to_string(o_.noise_seeds.size()) + " noise seeds");
    std::vector<ParameterSpace> pts = {space_};
    const auto base = Evaluate(pts, o_.packing_seeds);
    if (!base[0].ok)
      throw std::runtime_error("the model at --params failed on a recorded test: " + base[0].error);
    base_ = base[0];
    s_.before = base_.fits;
    // Noise realisations: each rerun seed's curves minus the model's mean.
    std::vector<ParameterSpace> one = {space_};
    for (uint64_t seed : o_.noise_seeds) {
      const auto e = Evaluate(one, {seed});
      if (!e[0].ok) throw std::runtime_error("a noise rerun failed: " + e[0].error);
      // One rerun minus the model's mean has variance s^2 (1 + 1/ns); the
      // residual has s^2 (1/nrec + 1/ns) when each recorded curve is the
      // mean of nrec specimens (1 for a lab test): rescale to the latter.
      const double ns = static_cast<double>(o_.packing_seeds.size());
      const double f = std::sqrt((1.0 / o_.recording_replicates + 1.0 / ns) / (1.0 + 1.0 / ns));
      noise_kpa_.push_back(f * (e[0].r - base_.r));
      if (seed == o_.noise_seeds.front()) {
        fingerprint_base_r_ = e[0].r;
        fingerprint_base_fits_ = e[0].fits;
      }
    }
    const Eigen::Index n = base_.r.size();
    white_kpa2_ = Eigen::VectorXd::Zero(n);
    weight_ = Eigen::VectorXd::Zero(n);
    Eigen::Index k0 = 0;
    for (size_t t = 0; t < base_.fits.size(); ++t) {
      const TestFit& f = base_.fits[t];
      const double floor = o_.noise_floor_relative * f.peak_lab_kpa;
      s_.noise_sd_kpa.push_back(AddBlock(t, LabWhiteVariance(lab_.tests[t]), floor, k0, false));
      std::vector<double> rt;
      for (size_t k = 0; k < f.grid.size(); ++k) rt.push_back(base_.r[k0 + k]);
      s_.residual_kpa.push_back(rt);
      k0 += f.grid.size();
    }
    for (size_t t : volumetric_tests_) {
      const TestFit& f = base_.fits[t];
      std::vector<double> lab_ev;
      for (double v : lab_.tests[t].volumetric_strain) lab_ev.push_back(kVolumetricUnit * v);
      double top = 0;
      for (double v : lab_ev) top = std::max(top, std::fabs(v));
      AddBlock(t, WhiteVariance(lab_ev), o_.noise_floor_relative * top, k0, true);
      k0 += f.grid.size();
    }
    const std::vector<double> m = CellMeans(base_.r);
    std::vector<std::vector<double>> mn;
    for (const auto& d : noise_kpa_) mn.push_back(CellMeans(d));
    for (size_t c = 0; c < cells_.size(); ++c) {
      const Cell& cell = cells_[c];
      const TestFit& f = base_.fits[cell.test];
      LocatedWindow lw;
      lw.sigma3_kpa = f.sigma3_kpa;
      lw.layers = f.layers;
      lw.window = kWindows[cell.window];
      if (cell.volumetric) lw.observable = "volumetric_strain";
      const Eigen::Index first = cell.points.front(), last = cell.points.back();
      lw.strain_from = f.grid[first - cell.offset];
      lw.strain_to = f.grid[last - cell.offset];
      lw.mean_residual_kpa = m[c];
      double var = white_kpa2_[first] / cell.points.size();
      for (const auto& v : mn) var += v[c] * v[c] / mn.size();
      lw.noise_kpa = std::sqrt(var);
      lw.exceeds = std::fabs(lw.mean_residual_kpa) > o_.locate_z * lw.noise_kpa;
      s_.windows.push_back(lw);
    }
    s_.bic_before = Bic(base_.r, static_cast<int>(free_.size()));
    int located = 0;
    for (const auto& w : s_.windows) located += w.exceeds;
    Log("locate: " + std::to_string(located) + " of " + std::to_string(s_.windows.size()) +
        " windows exceed the noise");
  }

  // The space of a model step: the free parameters plus `effects`, each
  // effect's range [neutral, min(upper, typical / free_step)], so that a
  // step of free_step from neutral is the fingerprint's point (typical)
  // unless the physical bound caps the range; the fingerprint's unit step is
  // then larger (unit_step_).
  ParameterSpace ModelSpace(const ParameterSpace& at,
                            const std::vector<const EffectDefinition*>& effects) const {
    ParameterSpace s = at;
    std::vector<std::string> names = free_;
    for (const auto* e : effects) {
      const EffectParameter& q = e->parameters.front();
      CalibrationParameter* c = s.Find("effect." + e->name + "." + q.name);
      c->lower = q.neutral;
      c->upper = std::min(q.upper, q.neutral + q.typical / o_.free_step);
      c->log_scale = false;
      c->value = std::clamp(c->value, c->lower, c->upper);
      names.push_back(c->name);
    }
    s.SetFree(names);
    return s;
  }

  // 2. Fingerprints (free parameters and candidates, one batch) and the
  // score test of every candidate.
  void Name() {
    ParameterSpace fs = space_;
    fs.SetFree(free_);
    const std::vector<double> u0 = UnitStart(fs);
    std::vector<ParameterSpace> pts;
    std::vector<double> steps;
    for (size_t j = 0; j < free_.size(); ++j) {
      std::vector<double> u = u0;
      const double h = u[j] + o_.free_step > 1.0 ? -o_.free_step : o_.free_step;
      u[j] += h;
      ParameterSpace p = fs;
      p.SetFreeValues(p.FromUnit(u));
      pts.push_back(p);
      steps.push_back(h);
    }
    // Each candidate's point in pts (-1: linearised, no run; -2: in
    // sub_pts, the pre-screen's points on its tests only).
    std::vector<int> fd_point;
    std::vector<ParameterSpace> sub_pts;
    std::vector<size_t> sub_candidate;
    for (const auto* e : candidates_) {
      ParameterSpace m = ModelSpace(space_, {e});
      std::vector<double> u = UnitStart(m);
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
      unit_step_.push_back((target - c->lower) / (c->upper - c->lower));
      u.at(ke) += unit_step_.back();  // the effect coordinate, from neutral (0)
      m.SetFreeValues(m.FromUnit(u));
      step_value_.push_back(m.Find(names[ke])->value - q.neutral);
      fd_space_.push_back(m);
      std::vector<double> lin;
      // Linearised only on q (its volumetric response is not first-order
      // known): with volumetric residuals, a finite difference.
      if (o_.linearised_boundary && volumetric_tests_.empty() &&
          LinearisedBoundaryResponse(e->name, step_value_.back(), fingerprint_base_fits_, &lin)) {
        linearised_.push_back(Eigen::Map<Eigen::VectorXd>(lin.data(), lin.size()));
        fd_point.push_back(-1);
      } else if (Prescreened(*e)) {
        linearised_.emplace_back();
        fd_point.push_back(-2);
        sub_candidate.push_back(fd_point.size() - 1);
        sub_pts.push_back(m);
      } else {
        linearised_.emplace_back();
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
    Log("name: fingerprints of " + std::to_string(free_.size()) + " free parameter(s) and " +
        std::to_string(candidates_.size()) + " candidate effect(s)" +
        (linearised ? " (" + std::to_string(linearised) + " linearised from the base run)" : ""));
    // Fingerprints on the first noise seed, not on the model's packings: a
    // finite difference carries the chaotic divergence of its trajectory
    // minus its base run's noise, and on the model's own packings that base
    // noise is also in the residual, which makes any noisy fingerprint look
    // like an explanation. On another packing the two are independent.
    const std::vector<uint64_t> fp_seeds = {o_.noise_seeds.front()};
    if (!sub_pts.empty())
      Log("name: " + std::to_string(sub_pts.size()) +
          " candidate(s) first on the pre-screen's tests (sigma3 " +
          ExactNumber(lab_.tests[screen_tests_.front()].sigma3_kpa) + " kPa)");
    std::vector<ParameterSpace> all = pts;
    all.insert(all.end(), sub_pts.begin(), sub_pts.end());
    std::vector<const LabData*> labs(pts.size(), &lab_);
    labs.resize(all.size(), &screen_lab_);
    auto ev = EvaluateOn(all, labs, fp_seeds);
    const std::vector<Evaluated> sub_ev(ev.begin() + pts.size(), ev.end());
    ev.resize(pts.size());
    // A free parameter's step that fails (a blow-up at a stiffer or
    // rougher point) is retried on the other side.
    for (size_t j = 0; j < free_.size(); ++j) {
      if (ev[j].ok) continue;
      Log("name: the step of " + free_[j] + " failed (" + ev[j].error +
          "); retrying the other side");
      std::vector<double> u = u0;
      steps[j] = -steps[j];
      u[j] = std::clamp(u[j] + steps[j], 0.0, 1.0);
      ParameterSpace p = fs;
      p.SetFreeValues(p.FromUnit(u));
      ev[j] = Evaluate({p}, fp_seeds)[0];
      if (!ev[j].ok)
        throw std::runtime_error("the finite difference of " + free_[j] +
                                 " failed on both sides: " + ev[j].error +
                                 "; leave it out with --free or lower --free-step");
    }
    const Eigen::Index n = base_.r.size();
    jp_ = Eigen::MatrixXd(n, static_cast<Eigen::Index>(free_.size()));
    for (size_t j = 0; j < free_.size(); ++j)
      jp_.col(j) = (ev[j].r - fingerprint_base_r_) / steps[j];
    // The pre-screen: candidates whose response on its tests is under
    // prescreen_signal_to_chaos times the chaos probe's there stop; the
    // others run on the remaining tests (their pre-screen runs are journal
    // hits). Without the probe (it failed) every candidate runs on.
    screened_.assign(candidates_.size(), false);
    prescreen_rms_.assign(candidates_.size(), 0.0);
    prescreen_ratio_.assign(candidates_.size(), 0.0);
    if (!sub_pts.empty()) {
      const Evaluated& probe = ev.back();
      const double chaos = probe.ok ? PrescreenRms(probe.fits, false) : 0.0;
      std::vector<ParameterSpace> go;
      std::string screened_names;
      for (size_t i = 0; i < sub_pts.size(); ++i) {
        const size_t c = sub_candidate[i];
        if (sub_ev[i].ok && chaos > 0) {
          prescreen_rms_[c] = PrescreenRms(sub_ev[i].fits, true);
          prescreen_ratio_[c] = prescreen_rms_[c] / chaos;
          Log("name: pre-screen " + candidates_[c]->name + " " + G(prescreen_rms_[c]) +
              " kPa rms (" + G(prescreen_ratio_[c]) + "x the chaos)");
          if (prescreen_ratio_[c] < o_.prescreen_signal_to_chaos) {
            screened_[c] = true;
            screened_names += (screened_names.empty() ? "" : ", ") + candidates_[c]->name + " (" +
                              G(prescreen_ratio_[c]) + "x)";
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
          G(o_.prescreen_signal_to_chaos) + "x: not run on the other tests; " +
          std::to_string(go.size()) + " run on");
      if (!go.empty()) {
        const auto ev2 = Evaluate(go, fp_seeds);
        ev.insert(ev.end(), ev2.begin(), ev2.end());
      }
    }
    for (size_t c = 0; c < candidates_.size(); ++c) {
      if (screened_[c]) {
        fingerprints_.push_back(Eigen::VectorXd::Zero(n));  // not used: never tested
        fingerprint_ok_.push_back(true);
        fingerprint_error_.emplace_back();
        continue;
      }
      if (fd_point[c] < 0) {
        fingerprints_.push_back(linearised_[c]);
        fingerprint_ok_.push_back(true);
        fingerprint_error_.emplace_back();
        continue;
      }
      const Evaluated& e = ev[fd_point[c]];
      Eigen::VectorXd je =
          e.ok ? Eigen::VectorXd(e.r - fingerprint_base_r_) : Eigen::VectorXd::Zero(n);
      fingerprints_.push_back(je);
      fingerprint_ok_.push_back(e.ok);
      fingerprint_error_.push_back(e.error);
    }
    const Evaluated& probe = ev[pts.size() - 1];
    if (probe.ok) {
      s_.chaos_rms_kpa = std::sqrt((probe.r - fingerprint_base_r_).squaredNorm() / n);
      Log("name: chaos probe (1e-9 move) differs from its base run by " + G(s_.chaos_rms_kpa) +
          " kPa rms");
    } else {
      Log("name: the chaos probe failed (" + probe.error + "); fingerprints are not screened");
    }
    s_.ranking = Score(base_.r, {});
    if (!s_.ranking.empty()) {
      const auto& b = s_.ranking.front();
      Log("name: best candidate " + b.effect + " (LM " + std::to_string(b.statistic) + ", p " +
          std::to_string(b.p_value) + ")");
    }
  }

  // The noise realisations, whitened. The fingerprint seed's own is not
  // independent of the fingerprints: the variance comes from the other
  // noise seeds.
  std::vector<Eigen::VectorXd> WhitenedNoise() const {
    std::vector<Eigen::VectorXd> nw;
    for (size_t k = 1; k < noise_kpa_.size(); ++k)
      nw.push_back(noise_kpa_[k].cwiseProduct(weight_));
    return nw;
  }

  // Score tests of the candidates not in `on` at residual r (kPa); the
  // effects already on join the free parameters' Jacobian.
  std::vector<CandidateScore> Score(const Eigen::VectorXd& r, const std::vector<size_t>& on) const {
    const Eigen::VectorXd w = weight_;
    Eigen::MatrixXd J(jp_.rows(), jp_.cols() + static_cast<Eigen::Index>(on.size()));
    J.leftCols(jp_.cols()) = jp_;
    for (size_t k = 0; k < on.size(); ++k) J.col(jp_.cols() + k) = fingerprints_[on[k]];
    const Eigen::MatrixXd Jw = w.asDiagonal() * J;
    const Eigen::VectorXd rw = r.cwiseProduct(w);
    const std::vector<Eigen::VectorXd> nw = WhitenedNoise();
    const Eigen::VectorXd white = white_kpa2_.cwiseProduct(w).cwiseProduct(w);
    std::vector<CandidateScore> out;
    for (size_t c = 0; c < candidates_.size(); ++c) {
      if (std::find(on.begin(), on.end(), c) != on.end()) continue;
      const EffectDefinition& d = *candidates_[c];
      const EffectParameter& q = d.parameters.front();
      CandidateScore cs;
      cs.effect = d.name;
      cs.parameter = q.name;
      cs.unit = q.unit;
      cs.description = d.description;
      cs.step = q.neutral + step_value_[c];
      cs.ok = fingerprint_ok_[c];
      cs.error = fingerprint_error_[c];
      if (!cs.ok) {
        cs.admissible = false;
        out.push_back(cs);
        continue;
      }
      if (screened_[c]) {
        cs.fingerprint_method = "prescreened";
        cs.fingerprint_rms_kpa = prescreen_rms_[c];
        cs.signal_to_chaos = prescreen_ratio_[c];
        cs.above_chaos = false;
        cs.admissible = false;
        out.push_back(cs);
        continue;
      }
      cs.fingerprint_rms_kpa = std::sqrt(fingerprints_[c].squaredNorm() / fingerprints_[c].size());
      const OmittedEffectScore t =
          ScoreOmittedEffect(rw, Jw, fingerprints_[c].cwiseProduct(w), nw, white);
      cs.statistic = t.statistic;
      cs.p_value = t.p_value;
      cs.explained_fraction = t.explained_fraction;
      cs.identifiable = t.identifiable;
      cs.estimate = q.neutral + t.strength * step_value_[c];
      cs.estimate_se = t.strength_se * std::fabs(step_value_[c]);
      // A response no larger than a 1e-9 move's divergence is chaos, not the
      // effect: the score test would read a random vector as a shape. A
      // linearised fingerprint has no divergence in it: not screened.
      cs.signal_to_chaos =
          s_.chaos_rms_kpa > 0 ? cs.fingerprint_rms_kpa / s_.chaos_rms_kpa : HUGE_VAL;
      cs.fingerprint_method = linearised_[c].size() > 0 ? "linearised" : "finite_difference";
      cs.above_chaos = linearised_[c].size() > 0 || cs.signal_to_chaos >= o_.min_signal_to_chaos;
      cs.admissible = t.identifiable && t.strength > 0 && cs.above_chaos;
      if (t.identifiable)
        for (size_t k = 0; k < cells_.size(); ++k) {
          double before = 0, after = 0;
          for (int i : cells_[k].points) {
            before += t.projected_residual[i] * t.projected_residual[i];
            const double a = t.projected_residual[i] - t.removed[i];
            after += a * a;
          }
          if (s_.windows[k].exceeds && before > 0 && after < 0.5 * before) {
            const LocatedWindow& lw = s_.windows[k];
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

  // Unit coordinates of `s`'s free parameters: those already known exactly
  // (unit_), effects not yet on at 0 (neutral).
  std::vector<double> UnitStart(const ParameterSpace& s) const {
    std::vector<double> u;
    for (const auto& n : s.FreeNames()) {
      const auto it = unit_.find(n);
      u.push_back(it != unit_.end() ? it->second : 0.0);
    }
    return u;
  }

  size_t CandidateIndex(const std::string& name) const {
    for (size_t c = 0; c < candidates_.size(); ++c)
      if (candidates_[c]->name == name) return c;
    throw std::logic_error("unknown candidate " + name);
  }

  // The Jacobian column of candidate c in a refit: its fingerprint, except
  // that a linearised one is replaced by a finite difference at the same
  // step (one batch, on the fingerprint seed, the first time): the
  // linearisation has the response's shape, which is all the score test
  // needs, but not its size at a typical strength, where the confinement it
  // changes feeds back into the dilation (docs/diagnosis.md).
  Eigen::VectorXd RefitColumn(size_t c) {
    if (linearised_.at(c).size() == 0) return fingerprints_.at(c);
    auto it = refit_column_.find(c);
    if (it == refit_column_.end()) {
      const Evaluated e = Evaluate({fd_space_.at(c)}, {o_.noise_seeds.front()})[0];
      Log("model: finite-difference Jacobian column of " + candidates_[c]->name +
          (e.ok ? "" : " failed (" + e.error + "); using its linearised fingerprint"));
      it = refit_column_
               .emplace(c, e.ok ? Eigen::VectorXd(e.r - fingerprint_base_r_) : fingerprints_[c])
               .first;
    }
    return it->second;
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
  Refitted Refit(const ParameterSpace& ms) {
    OptimizerOptions oo;
    oo.global = "none";
    oo.local = "ceres";
    oo.ceres_iterations = o_.ceres_iterations;
    oo.derivative_step = o_.free_step;
    // Start near the Gauss-Newton step: the Jacobian is the fingerprints
    // the score test already relied on, and the default radius (half a step)
    // left a concealed effect's refit at half its strength in three
    // iterations (docs/diagnosis.md).
    oo.initial_trust_region_radius = 1e3;
    // The Jacobian is the one of step 2 (free parameters and fingerprints,
    // per unit coordinate, whitened), frozen: one batch per iteration.
    {
      const auto names = ms.FreeNames();
      Eigen::MatrixXd J(jp_.rows(), static_cast<Eigen::Index>(names.size()));
      for (size_t j = 0; j < names.size(); ++j) {
        const auto fit = std::find(free_.begin(), free_.end(), names[j]);
        if (fit != free_.end()) {
          J.col(j) = jp_.col(fit - free_.begin());
        } else {
          size_t c = 0;
          while (c < candidates_.size() && names[j] != "effect." + candidates_[c]->name + "." +
                                                           candidates_[c]->parameters.front().name)
            ++c;
          J.col(j) = RefitColumn(c) / unit_step_.at(c);  // per unit coordinate
        }
      }
      const Eigen::MatrixXd Jw = weight_.asDiagonal() * J;
      oo.frozen_jacobian.resize(Jw.size());
      for (Eigen::Index i = 0; i < Jw.rows(); ++i)
        for (Eigen::Index j = 0; j < Jw.cols(); ++j)
          oo.frozen_jacobian[i * Jw.cols() + j] = Jw(i, j);
    }
    const Eigen::VectorXd w = weight_;
    std::map<std::string, Evaluated> seen;
    auto evaluate = [&](const std::vector<std::vector<double>>& us) {
      std::vector<ParameterSpace> pts;
      for (const auto& u : us) {
        ParameterSpace p = ms;
        p.SetFreeValues(p.FromUnit(u));
        pts.push_back(p);
      }
      const auto ev = Evaluate(pts, o_.packing_seeds);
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
    Refitted out{Minimize(evaluate, UnitStart(ms), oo), ms, {}, {}};
    if (o_.polish_iterations > 0) {
      OptimizerOptions po = oo;
      po.frozen_jacobian.clear();
      po.ceres_iterations = o_.polish_iterations;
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

  // The standard error of free parameter `name` at a polished refit, from
  // the refit's own Jacobian there (marginal over the other free
  // parameters, the noise realisations' variance), converted from the unit
  // coordinate to the parameter's unit. Along a valley the effect shares
  // with the free parameters the projection leaves little of its column and
  // the error is large, as it should be; the linearised one at the start
  // does not see a response that saturates (docs/diagnosis_selftest.md,
  // "Session 16").
  double RefitStandardError(const Refitted& w, const std::string& name) const {
    const auto names = w.fit.FreeNames();
    const auto k =
        static_cast<Eigen::Index>(std::find(names.begin(), names.end(), name) - names.begin());
    if (k >= w.jacobian.cols()) throw std::logic_error("no free parameter " + name);
    const Eigen::VectorXd white = white_kpa2_.cwiseProduct(weight_).cwiseProduct(weight_);
    const double se_unit = MarginalStandardError(w.jacobian, k, WhitenedNoise(), white);
    // d(value)/d(unit) at the point, by a central difference of the map.
    std::vector<double> lo = w.summary.best_unit, hi = lo;
    const double h = 1e-6;
    lo[k] -= h;
    hi[k] += h;
    const double dvdu = (w.fit.FromUnit(hi)[k] - w.fit.FromUnit(lo)[k]) / (2 * h);
    return se_unit * std::fabs(dvdu);
  }

  // 3. Switch on the best significant candidate, refit, keep if BIC falls;
  // then the next. The comparison is against the same refit without the
  // candidate (the null refit), not against the starting point: on a chaotic
  // DEM objective any refit of the free parameters finds a luckier point, so
  // a BIC drop from the start alone credits the candidate with what the
  // refit of the others did (session 6: membrane_restraint "kept" at a
  // value whose radial stress is under 0.5 kPa).
  void Model() {
    ParameterSpace at = space_;
    Eigen::VectorXd r = base_.r;
    std::vector<size_t> on;
    std::vector<CandidateScore> ranking = s_.ranking;
    double bic = s_.bic_before;
    s_.after = s_.before;
    s_.bic_after = bic;
    s_.params_after = s_.params_before;
    for (int step = 0; step < o_.max_effects; ++step) {
      // The significant candidates refitted at this step, best-ranked first.
      std::vector<const CandidateScore*> contenders;
      for (const auto& c : ranking)
        if (c.admissible && c.p_value < o_.alpha &&
            static_cast<int>(contenders.size()) < o_.refit_candidates)
          contenders.push_back(&c);
      if (contenders.empty()) break;
      std::vector<const EffectDefinition*> effects;
      for (size_t k : on) effects.push_back(candidates_[k]);
      const int k_null = static_cast<int>(free_.size() + on.size());
      // One null refit for all contenders: it does not depend on them.
      double bic_null = bic;
      int null_evaluations = 0;
      std::vector<TestFit> fits_null;
      if (o_.null_refit) {
        const ParameterSpace ns = ModelSpace(at, effects);
        std::string names;
        for (const CandidateScore* c : contenders) names += (names.empty() ? "" : ", ") + c->effect;
        Log("model: null refit of " + std::to_string(ns.FreeCount()) + " parameters without " +
            names + " (Ceres)");
        const Refitted null_fit = Refit(ns);
        null_evaluations = null_fit.summary.evaluations;
        bic_null = Bic(null_fit.best.r, k_null);
        fits_null = null_fit.best.fits;
        Log("model: null refit BIC " + G(bic) + " -> " + G(bic_null));
      }
      // Each contender's refit; the step takes the one with the lowest BIC
      // (the score test is linear at the start, the refit is not: two
      // candidates with near-parallel fingerprints rank by luck of the
      // noise, their refits by what they explain).
      ModelStep st;
      Refitted with;
      size_t ci = 0;
      std::vector<ModelStep::Alternative> tried;
      for (const CandidateScore* c : contenders) {
        const size_t cc = CandidateIndex(c->effect);
        std::vector<const EffectDefinition*> e = effects;
        e.push_back(candidates_[cc]);
        const ParameterSpace ms = ModelSpace(at, e);
        Log("model: " + c->effect + " switched on, refitting " + std::to_string(ms.FreeCount()) +
            " parameters (Ceres)");
        Refitted w = Refit(ms);
        const EffectParameter& q = candidates_[cc]->parameters.front();
        const double value = w.fit.Find("effect." + c->effect + "." + q.name)->value;
        const double bic_w = Bic(w.best.r, k_null + 1);
        Log("model: " + c->effect + " refitted: " + q.name + " = " + G(value) + " " + q.unit +
            ", BIC " + G(bic_w));
        const bool own = w.jacobian.size() > 0;
        const double se =
            own ? RefitStandardError(w, "effect." + c->effect + "." + q.name) : c->estimate_se;
        const std::string se_method = own ? "refit Jacobian" : "linearised at the start";
        tried.push_back({c->effect, value, bic_w, w.summary.evaluations, se, se_method});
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
        }
      }
      st.bic_before = bic;
      st.bic_null = bic_null;
      st.null_evaluations = null_evaluations;
      st.fits_null = fits_null;
      for (const auto& t : tried)
        if (t.effect != st.effect) st.alternatives.push_back(t);
      const ParameterSpace& fit = with.fit;
      const Evaluated& best_eval = with.best;
      const EffectParameter& q = candidates_[ci]->parameters.front();
      // Kept on positive evidence (Kass & Raftery: a BIC drop of 2 or more)
      // against both the start and the null refit, not on any drop: a refit
      // that only trades one test's misfit for another's moves BIC by a
      // fraction of a unit.
      st.kept = st.bic_after <= std::min(st.bic_before, st.bic_null) - o_.min_bic_drop &&
                st.value > q.neutral;
      Log("model: " + st.effect + " " + q.name + " = " + G(st.value) + " " + q.unit + ", BIC " +
          G(st.bic_before) + " (null refit " + G(st.bic_null) + ") -> " + G(st.bic_after) +
          (st.kept ? " (kept)" : " (not kept)"));
      s_.steps.push_back(st);
      if (!st.kept) break;
      const auto fit_names = fit.FreeNames();
      for (size_t j = 0; j < fit_names.size(); ++j) unit_[fit_names[j]] = with.summary.best_unit[j];
      at = fit;
      at.SetFree({});
      r = best_eval.r;
      on.push_back(ci);
      bic = st.bic_after;
      s_.after = st.fits;
      s_.bic_after = bic;
      // With the model's effects and the kept ones, so that `--params
      // params_after.toml` reruns the refitted model as it is.
      s_.params_after = ParamsFromSpace(at);
      s_.params_after.effects = EffectsFromSpace(at);
      // The verdict in the order the effects were added (most significant
      // first), at the latest refit's values.
      s_.verdict.clear();
      for (size_t k : on) {
        const EffectParameter& qk = candidates_[k]->parameters.front();
        s_.verdict.push_back(
            {candidates_[k]->name,
             {{qk.name, at.Find("effect." + candidates_[k]->name + "." + qk.name)->value}}});
      }
      ranking = Score(r, on);
    }
    s_.plain_words = PlainWords();
  }

  std::string PlainWords() const {
    std::string t;
    const CandidateScore* top = s_.ranking.empty() ? nullptr : &s_.ranking.front();
    int located = 0;
    for (const auto& w : s_.windows) located += w.exceeds;
    t += std::to_string(located) + " of " + std::to_string(s_.windows.size()) +
         " test windows differ from the recordings by more than the noise. ";
    if (s_.verdict.empty()) {
      if (!top || !(top->admissible && top->p_value < o_.alpha)) {
        t += "Nothing is missing beyond the noise: no candidate's score test is significant at "
             "alpha = " +
             G(o_.alpha);
        if (top) t += " (the strongest, " + top->effect + ", has p = " + G(top->p_value) + ")";
        t += ".";
      } else {
        t += top->effect + " is significant by the score test (p = " + G(top->p_value) +
             "), but refitting it does not lower BIC by " + G(o_.min_bic_drop) +
             " or more below the start and the same refit without it, so no effect is kept: "
             "what the refit gains, the free parameters gain without it, or the mismatch is not "
             "one of the candidates' shapes.";
      }
      return t;
    }
    for (size_t k = 0; k < s_.steps.size(); ++k) {
      const ModelStep& st = s_.steps[k];
      if (!st.kept) continue;
      const CandidateScore* c = nullptr;
      for (const auto& r : s_.ranking)
        if (r.effect == st.effect) c = &r;
      const EffectDefinition* d = FindEffect(st.effect);
      t += (k == 0 ? "The physics most likely missing is " : "A second effect is also missing: ") +
           st.effect + " (" + d->description + "): " + st.parameter + " = " + G(st.value) + " " +
           st.unit + " (s.e. " + G(st.se) + ") lowers BIC from " + G(st.bic_before) + " to " +
           G(st.bic_after) + ". ";
      if (c && !c->explains.empty()) {
        t += "It explains ";
        for (size_t i = 0; i < c->explains.size() && i < 6; ++i)
          t += (i ? "; " : "") + c->explains[i];
        if (c->explains.size() > 6)
          t += "; and " + std::to_string(c->explains.size() - 6) + " more";
        t += ". ";
      }
    }
    return t;
  }

  struct Cell {
    size_t test = 0;
    int window = 0;
    Eigen::Index offset = 0;  // of the test's block in the residual vector
    bool volumetric = false;  // a volumetric-strain block (else q)
    std::vector<int> points;
  };
  std::vector<size_t> volumetric_tests_;  // tests whose volumetric strain is compared

  const LabData& lab_;
  const DiagnosisOptions& o_;
  std::chrono::steady_clock::time_point t0_;
  ParameterSpace space_;
  std::vector<std::string> free_;
  std::map<std::string, double> unit_;  // exact unit coordinates of the current point
  std::vector<const EffectDefinition*> candidates_;
  TestRunSettings settings_;
  std::unique_ptr<CalibrationRunner> runner_;
  DiagnosisSummary s_;
  Evaluated base_;
  Eigen::VectorXd fingerprint_base_r_;          // the model on the fingerprint seed
  std::vector<TestFit> fingerprint_base_fits_;  // and its curves
  std::vector<Eigen::VectorXd> linearised_;     // per candidate; empty = finite difference
  std::vector<ParameterSpace> fd_space_;        // per candidate: its fingerprint's point
  std::map<size_t, Eigen::VectorXd> refit_column_;
  std::vector<Eigen::VectorXd> noise_kpa_;
  Eigen::VectorXd white_kpa2_, weight_;
  std::vector<Cell> cells_;
  Eigen::MatrixXd jp_;
  std::vector<Eigen::VectorXd> fingerprints_;
  std::vector<bool> fingerprint_ok_;
  std::vector<std::string> fingerprint_error_;
  std::vector<double> step_value_;
  std::vector<double> unit_step_;     // fingerprint step per candidate, unit coordinates
  LabData screen_lab_;                // the pre-screen's tests (ChoosePrescreenTests)
  std::vector<size_t> screen_tests_;  // their indices in lab_
  std::vector<bool> screened_;        // per candidate: stopped by the pre-screen
  std::vector<double> prescreen_rms_, prescreen_ratio_;
};

}  // namespace

DiagnosisSummary RunDiagnosis(const LabData& lab, const ParamsFile& params,
                              const DiagnosisOptions& options) {
  Diagnosis d(lab, params, options);
  return d.Run();
}

}  // namespace demcal
