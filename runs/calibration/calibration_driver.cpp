#include "calibration_driver.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <stdexcept>

#include "runs/calibration/calibration_report.h"
#include "runs/campaign/append_journal.h"

namespace demcal {

ParamsFile ParamsFromSpace(const ParameterSpace& space) {
  ParamsFile p;
  for (const auto& c : space.parameters()) {
    const size_t dot = c.name.find('.');
    const std::string section = c.name.substr(0, dot), key = c.name.substr(dot + 1);
    if (c.name == kGridRibRadiusParameter) {
      p.grid_rib_radius = c.value;
    } else if (section == "clay" || section == "geogrid") {
      MicroParameters& m = section == "clay" ? p.clay : p.geogrid;
      m.*(FindMicroParameter(key)->field) = c.value;
    } else if (c.name == "interface.grid_soil_friction") {
      p.grid_soil_friction = c.value;
    }
  }
  return p;
}

std::vector<EffectRequest> EffectsFromSpace(const ParameterSpace& space) {
  std::vector<EffectRequest> out;
  for (const auto& e : EffectTable()) {
    EffectRequest r{e.name, {}};
    bool on = false;
    for (const auto& q : e.parameters) {
      const CalibrationParameter* c = space.Find("effect." + e.name + "." + q.name);
      if (c && c->value != q.neutral) on = true;
      if (c) r.values[q.name] = c->value;
    }
    if (on) out.push_back(r);
  }
  return out;
}

void SpaceFromParams(const ParamsFile& params, ParameterSpace* space) {
  for (auto& c : space->mutable_parameters()) {
    const size_t dot = c.name.find('.');
    const std::string section = c.name.substr(0, dot), key = c.name.substr(dot + 1);
    if (c.name == kGridRibRadiusParameter) {
      c.value = params.grid_rib_radius;
    } else if (section == "clay" || section == "geogrid") {
      const MicroParameters& m = section == "clay" ? params.clay : params.geogrid;
      c.value = m.*(FindMicroParameter(key)->field);
    } else if (c.name == "interface.grid_soil_friction") {
      c.value = params.grid_soil_friction;
    }
  }
  for (const EffectRequest& e : params.effects)
    for (const auto& [k, v] : e.values)
      if (CalibrationParameter* c = space->Find("effect." + e.name + "." + k)) c->value = v;
}

namespace {

double Since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

LabData Subset(const LabData& lab, const StageConfig& st) {
  const StageKind kind = st.kind;
  const std::string& stage = st.name;
  LabData s = lab;
  s.tests.clear();
  for (const auto& t : lab.tests) {
    const bool pressure = st.sigma3_kpa.empty() ||
                          std::any_of(st.sigma3_kpa.begin(), st.sigma3_kpa.end(),
                                      [&](double v) { return std::fabs(v - t.sigma3_kpa) < 1e-9; });
    if (pressure &&
        (kind == StageKind::kValidation || (kind == StageKind::kClay && t.layers == 0) ||
         (kind == StageKind::kInterface && t.layers > 0)))
      s.tests.push_back(t);
  }
  if (s.tests.empty())
    throw std::invalid_argument("the lab data " + lab.source + " has no " +
                                (kind == StageKind::kClay
                                     ? std::string("plain-soil tests (layers = 0)")
                                     : std::string("reinforced tests (layers > 0)")) +
                                ", which stage '" + stage +
                                "' fits; add them to the file or leave the stage out with "
                                "--stages");
  return s;
}

int ExpectedEvaluations(const OptimizerOptions& o, size_t n) {
  if (n == 0) return 1;
  int e = 1 + (o.global != "none" ? o.global_evaluations : 0);
  if (o.local == "ceres")
    e += o.ceres_iterations * static_cast<int>(n + 1) + 1;
  else if (o.local != "none")
    e += o.local_evaluations;
  return e;
}

class Calibration {
 public:
  Calibration(const CalibrationConfig& c, const LabData& lab, const TensileTarget& t,
              const CalibrationRunOptions& o)
      : config_(c), lab_(lab), tensile_(t), options_(o), t0_(std::chrono::steady_clock::now()) {
    std::filesystem::create_directories(o.out_dir);
    runner_ = std::make_unique<CalibrationRunner>(
        o.out_dir + "/journal.csv", TextHash(c.Describe() + "\n" + o.data_identity), o.resume,
        o.cache_dir, o.workers, c.threads_per_run, o.retry_failed);
    runner_->set_verbose(!o.quiet);
    summary_.start = c.space;
    space_ = c.space;
  }

  CalibrationSummary Run() {
    const std::vector<std::string> stages =
        options_.stages.empty() ? config_.stages : options_.stages;
    // Check every stage before the first run: a bad stage late in the list
    // must not waste the ones before it.
    for (const auto& name : stages) {
      CheckStageName(config_, name);
      const StageConfig& st = config_.stage.at(name);
      if (st.kind == StageKind::kClay || st.kind == StageKind::kInterface) Subset(lab_, st);
    }
    for (const auto& name : stages) {
      const StageConfig& st = config_.stage.at(name);
      if (st.kind == StageKind::kFullScale) {
        RunFullScale();
      } else {
        RunStage(st);
        if (st.kind == StageKind::kValidation) RunRobustness();
      }
      summary_.calibrated = space_;
      summary_.wall_time_s = Since(t0_);
      summary_.dem_runs = runner_->stats().dem_runs;
      summary_.resumed_dem_runs = runner_->stats().resumed_runs;
      summary_.resumed_run_time_s = runner_->stats().resumed_run_time_s;
      WriteCalibrationOutputs(config_, lab_, tensile_, summary_, options_.out_dir, options_.report);
    }
    return summary_;
  }

 private:
  // Runs of every test on every seed, test-major.
  std::vector<DemRequest> Requests(const ParameterSpace& space, const LabData& tests,
                                   const std::vector<uint64_t>& seeds, double scale) const {
    const TestRunSettings settings{scale, config_.strain, config_.inertial_number,
                                   ParamsFromSpace(summary_.start).clay};
    return TestRequests(tests, seeds, ParamsFromSpace(space), EffectsFromSpace(space), settings);
  }

  void RunStage(const StageConfig& st) {
    const auto ts = std::chrono::steady_clock::now();
    const RunnerStats before = runner_->stats();
    CalibrationStageSummary ss;
    ss.name = st.name;
    ss.free = st.free;
    space_.SetFree(st.free);
    std::string err;
    if (!space_.IsValid(&err)) throw std::invalid_argument("stage " + st.name + ": " + err);
    const bool tensile = st.kind == StageKind::kGeogrid;
    const LabData tests = tensile ? LabData{} : Subset(lab_, st);
    const std::vector<uint64_t>& seeds =
        st.packing_seeds.empty() ? config_.packing_seeds : st.packing_seeds;
    const int expected = ExpectedEvaluations(st.optimizer, space_.FreeCount());
    int stage_evals = 0;
    double dem_time = 0;
    int dem_evals = 0;

    ParameterSpace probe = space_;
    auto evaluate = [&](const std::vector<std::vector<double>>& pts) {
      std::vector<DemRequest> rq;
      std::vector<size_t> first;
      for (const auto& u : pts) {
        probe.SetFreeValues(probe.FromUnit(u));
        const ParamsFile p = ParamsFromSpace(probe);
        first.push_back(rq.size());
        if (tensile) {
          DemRequest r;
          r.kind = DemRunKind::kTensile;
          r.params = p;
          rq.push_back(r);
        } else {
          for (auto& r : Requests(probe, tests, seeds, config_.scale)) rq.push_back(r);
        }
      }
      const size_t ran_before = runner_->stats().dem_runs;
      const auto tb = std::chrono::steady_clock::now();
      const std::vector<DemResult> runs = runner_->Run(rq);
      if (runner_->stats().dem_runs > ran_before) {
        dem_time += Since(tb);
        dem_evals += static_cast<int>(pts.size());
      }
      std::vector<PointEvaluation> out(pts.size());
      for (size_t i = 0; i < pts.size(); ++i) {
        PointEvaluation& pe = out[i];
        const size_t n = tensile ? 1 : tests.tests.size() * seeds.size();
        std::vector<DemResult> mine(runs.begin() + first[i], runs.begin() + first[i] + n);
        pe.error = FirstRunError(mine.begin(), mine.end());
        pe.ok = pe.error.empty();
        if (!pe.ok) continue;
        try {
          ObjectiveResult obj;
          if (tensile) {
            AddTensileTerms(tensile_, {mine[0].peak, mine[0].strain_at_peak},
                            config_.objective.weights, &obj);
          } else {
            obj = CompareCurves(tests, MeanCurves(tests, mine, seeds.size()), config_.objective);
          }
          pe.residuals = obj.residuals;
          pe.objective = obj.value;
        } catch (const std::exception& e) {
          pe.ok = false;
          pe.error = e.what();
        }
      }
      return out;
    };
    auto on_point = [&](const OptimizerTrace& t, double best) {
      ++stage_evals;
      HistoryRow h;
      h.stage = st.name;
      h.phase = t.phase;
      h.evaluation = static_cast<int>(summary_.history.size()) + 1;
      ParameterSpace s = space_;
      s.SetFreeValues(s.FromUnit(t.unit));
      for (const auto& p : s.parameters()) h.values.push_back(p.value);
      h.objective = t.objective;
      h.best = best;
      h.ok = t.ok;
      summary_.history.push_back(h);
      if (options_.quiet) return;
      const double per = dem_evals > 0 ? dem_time / dem_evals : 0;
      const double left = per * std::max(0, expected - stage_evals);
      std::fprintf(stderr,
                   "[%7.1f s] stage %-10s evaluation %3d/~%d (%s) objective %.5g, best %.5g, "
                   "%.1f s/evaluation, ~%.0f s left in stage\n",
                   Since(t0_), st.name.c_str(), stage_evals, expected, t.phase.c_str(), t.objective,
                   best, per, left);
    };
    if (!options_.quiet)
      std::fprintf(stderr, "[%7.1f s] stage %s: %zu free parameter(s), %s\n", Since(t0_),
                   st.name.c_str(), space_.FreeCount(),
                   tensile ? "geogrid tensile target"
                           : (std::to_string(tests.tests.size()) + " recorded test(s)").c_str());
    const OptimizerSummary os =
        Minimize(evaluate, space_.ToUnit(space_.FreeValues()), st.optimizer, on_point);
    if (os.best_unit.empty() && space_.FreeCount() > 0)
      throw std::runtime_error("stage " + st.name + ": no evaluation succeeded");
    if (space_.FreeCount() > 0) space_.SetFreeValues(space_.FromUnit(os.best_unit));
    if (std::isnan(os.start_objective) && os.best_unit.empty())
      throw std::runtime_error("stage " + st.name + ": the DEM runs failed");
    // Noise probe: the objective at the best point moved by 1e-9 of every
    // range. Under common random numbers such a change only perturbs the
    // trajectory (DEM is chaotic), so the spread is the objective's noise
    // floor, the scale below which the optimiser cannot tell points apart.
    if (space_.FreeCount() > 0 && config_.noise_probes > 0 && !tensile) {
      std::vector<std::vector<double>> probes;
      for (int k = 0; k < config_.noise_probes; ++k) {
        std::vector<double> u = os.best_unit;
        for (double& v : u) v = std::clamp(v + ((k % 2) ? -1 : 1) * 1e-9 * (1 + k / 2), 0.0, 1.0);
        probes.push_back(u);
      }
      const auto pe = evaluate(probes);
      std::vector<double> f = {os.best_objective};
      for (const auto& e : pe)
        if (e.ok) f.push_back(e.objective);
      double mean = 0, var = 0;
      for (double v : f) mean += v / f.size();
      for (double v : f) var += (v - mean) * (v - mean) / std::max<size_t>(1, f.size() - 1);
      ss.noise_objectives = f;
      ss.objective_noise_sd = std::sqrt(var);
      if (!options_.quiet)
        std::fprintf(stderr, "[%7.1f s] stage %s: objective noise s.d. %.3g (%zu probes)\n",
                     Since(t0_), st.name.c_str(), ss.objective_noise_sd, f.size() - 1);
    }
    // The stage's fits at its best point (served from the journal).
    const ParamsFile best = ParamsFromSpace(space_);
    if (tensile) {
      DemRequest r;
      r.kind = DemRunKind::kTensile;
      r.params = best;
      ss.tensile = true;
      ss.tensile_run = runner_->Run({r})[0];
    } else {
      const auto runs = runner_->Run(Requests(space_, tests, seeds, config_.scale));
      for (const auto& r : runs)
        if (!r.ok) throw std::runtime_error("stage " + st.name + ": " + r.error);
      ss.fits =
          CompareCurves(tests, MeanCurves(tests, runs, seeds.size()), config_.objective).tests;
      if (st.kind == StageKind::kValidation) {
        summary_.validation = ss.fits;
        summary_.peak_order_kept = PeakOrderKept(ss.fits);
      }
    }
    ss.evaluations = os.evaluations;
    ss.objective_start = os.start_objective;
    ss.objective = os.best_unit.empty() ? os.start_objective : os.best_objective;
    ss.global_message = os.global_message;
    ss.local_message = os.local_message;
    ss.dem_runs = runner_->stats().dem_runs - before.dem_runs;
    ss.journal_hits = runner_->stats().journal_hits - before.journal_hits;
    ss.wall_time_s = Since(ts);
    summary_.evaluations += os.evaluations;
    summary_.stages.push_back(ss);
    space_.SetFree({});
    if (!options_.quiet)
      std::fprintf(stderr,
                   "[%7.1f s] stage %s done: objective %.5g -> %.5g in %d evaluations, %zu DEM "
                   "runs (%zu from the journal), %.0f s\n",
                   Since(t0_), st.name.c_str(), ss.objective_start, ss.objective, ss.evaluations,
                   ss.dem_runs, ss.journal_hits, ss.wall_time_s);
  }

  // For every sigma3, the simulated peaks rank the layer counts as the
  // recorded peaks do.
  static bool PeakOrderKept(const std::vector<TestFit>& fits) {
    for (const auto& a : fits)
      for (const auto& b : fits)
        if (a.sigma3_kpa == b.sigma3_kpa && a.layers < b.layers &&
            (a.peak_lab_kpa < b.peak_lab_kpa) != (a.peak_sim_kpa < b.peak_sim_kpa))
          return false;
    return true;
  }

  void RunRobustness() {
    if (config_.robustness_seeds.empty()) return;
    LabData tests = lab_;
    tests.tests.clear();
    for (const auto& t : lab_.tests)
      if (config_.robustness_sigma3_kpa.empty() ||
          std::any_of(config_.robustness_sigma3_kpa.begin(), config_.robustness_sigma3_kpa.end(),
                      [&](double s) { return std::fabs(s - t.sigma3_kpa) < 1e-9; }))
        tests.tests.push_back(t);
    if (tests.tests.empty()) return;
    std::vector<uint64_t> seeds = {config_.packing_seeds[0]};
    for (uint64_t s : config_.robustness_seeds) seeds.push_back(s);
    const std::vector<DemRequest> rq = Requests(space_, tests, seeds, config_.scale);
    if (!options_.quiet)
      std::fprintf(stderr, "[%7.1f s] robustness: %zu tests on %zu other packing seeds\n",
                   Since(t0_), tests.tests.size(), config_.robustness_seeds.size());
    const auto runs = runner_->Run(rq);
    summary_.robustness.clear();
    const size_t n = tests.tests.size();
    for (size_t i = 0; i < n; ++i) {
      RobustnessRow row;
      row.sigma3_kpa = tests.tests[i].sigma3_kpa;
      row.layers = tests.tests[i].layers;
      for (size_t s = 0; s < seeds.size(); ++s)
        if (runs[i * seeds.size() + s].ok) row.peaks_kpa.push_back(runs[i * seeds.size() + s].peak);
      if (row.peaks_kpa.empty()) continue;
      double sum = 0, sum2 = 0;
      for (double v : row.peaks_kpa) sum += v;
      row.mean = sum / row.peaks_kpa.size();
      for (double v : row.peaks_kpa) sum2 += (v - row.mean) * (v - row.mean);
      row.sd = row.peaks_kpa.size() > 1 ? std::sqrt(sum2 / (row.peaks_kpa.size() - 1)) : 0;
      row.min = *std::min_element(row.peaks_kpa.begin(), row.peaks_kpa.end());
      row.max = *std::max_element(row.peaks_kpa.begin(), row.peaks_kpa.end());
      summary_.robustness.push_back(row);
    }
    const std::string failed = FirstRunError(runs.begin(), runs.end());
    if (!failed.empty()) {
      // The peaks of the runs that went through are still reported above.
      std::fprintf(stderr, "[%7.1f s] robustness: a run failed (%s); no packing-mean fit\n",
                   Since(t0_), failed.c_str());
      return;
    }
    summary_.packing_mean =
        CompareCurves(tests, MeanCurves(tests, runs, seeds.size()), config_.objective).tests;
    summary_.packing_mean_seeds = seeds.size();
    summary_.packing_mean_order_kept = PeakOrderKept(summary_.packing_mean);
  }

  void RunFullScale() {
    LabData tests = lab_;
    tests.tests.clear();
    for (const auto& t : lab_.tests)
      if (std::fabs(t.sigma3_kpa - config_.full_scale_sigma3_kpa) < 1e-9 &&
          std::find(config_.full_scale_layers.begin(), config_.full_scale_layers.end(), t.layers) !=
              config_.full_scale_layers.end())
        tests.tests.push_back(t);
    if (tests.tests.empty())
      throw std::invalid_argument("stage fullscale: the lab data has no test at sigma3 = " +
                                  std::to_string(config_.full_scale_sigma3_kpa) +
                                  " kPa with the layer counts of full_scale_layers");
    if (!options_.quiet)
      std::fprintf(stderr, "[%7.1f s] stage fullscale: %zu test(s) at scale %g\n", Since(t0_),
                   tests.tests.size(), config_.full_scale);
    const auto ts = std::chrono::steady_clock::now();
    const RunnerStats before = runner_->stats();
    std::vector<DemRequest> rq =
        Requests(space_, tests, {config_.packing_seeds[0]}, config_.full_scale);
    for (DemRequest& r : rq) r.loading_ramp_strain = config_.full_scale_loading_ramp;
    const auto runs = runner_->Run(rq);
    for (const auto& r : runs)
      if (!r.ok) throw std::runtime_error("stage fullscale: " + r.error);
    summary_.full_scale = CompareCurves(tests, MeanCurves(tests, runs, 1), config_.objective).tests;
    summary_.full_scale_particles = runs[0].particles;
    CalibrationStageSummary ss;
    ss.name = "fullscale";
    ss.evaluations = 1;
    ss.fits = summary_.full_scale;
    ss.dem_runs = runner_->stats().dem_runs - before.dem_runs;
    ss.journal_hits = runner_->stats().journal_hits - before.journal_hits;
    ss.wall_time_s = Since(ts);
    ss.objective_start = ss.objective =
        CompareCurves(tests, MeanCurves(tests, runs, 1), config_.objective).value;
    summary_.stages.push_back(ss);
  }

  const CalibrationConfig& config_;
  const LabData& lab_;
  const TensileTarget& tensile_;
  const CalibrationRunOptions& options_;
  std::chrono::steady_clock::time_point t0_;
  std::unique_ptr<CalibrationRunner> runner_;
  ParameterSpace space_;
  CalibrationSummary summary_;
};

}  // namespace

CalibrationSummary RunCalibration(const CalibrationConfig& config, const LabData& lab,
                                  const TensileTarget& tensile,
                                  const CalibrationRunOptions& options) {
  std::string err;
  if (!config.IsValid(&err)) throw std::invalid_argument(config.source + ": " + err);
  const CalibrationConfig resolved = ResolveDrainage(config, lab);
  if (!resolved.IsValid(&err)) throw std::invalid_argument(config.source + ": " + err);
  Calibration c(resolved, lab, tensile, options);
  return c.Run();
}

}  // namespace demcal
