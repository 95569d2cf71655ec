#include "calibration_stages.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdarg>
#include <cstdio>
#include <stdexcept>
#include <thread>

#include "calibrate/model_parameters.h"

namespace demcal {

namespace {

double Since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

void Say(const CalibrationLog& log, const std::string& m) {
  if (log) log(m);
}

std::string Format(const char* fmt, ...) __attribute__((format(printf, 1, 2)));
std::string Format(const char* fmt, ...) {
  char buf[512];
  va_list ap;
  va_start(ap, fmt);
  std::vsnprintf(buf, sizeof(buf), fmt, ap);
  va_end(ap);
  return buf;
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

// Runs of every test on every seed, test-major.
std::vector<DemRequest> Requests(const CalibrationConfig& config, const ParameterSpace& space,
                                 const MicroParameters& packing_clay, const LabData& tests,
                                 const std::vector<uint64_t>& seeds, double scale) {
  const TestRunSettings settings{scale, config.strain, config.inertial_number, packing_clay};
  return TestRequests(tests, seeds, ParamsFromSpace(space), EffectsFromSpace(space), settings);
}

DemRequest TensileRequest(const ParameterSpace& space) {
  DemRequest r;
  r.kind = DemRunKind::kTensile;
  r.params = ParamsFromSpace(space);
  return r;
}

}  // namespace

LabData StageTests(const LabData& lab, const StageConfig& st) {
  const StageKind kind = st.kind;
  const std::string& stage = st.name;
  LabData s = lab;
  s.tests.clear();
  for (const auto& t : lab.tests) {
    const bool pressure = st.sigma3_kpa.empty() ||
                          std::any_of(st.sigma3_kpa.begin(), st.sigma3_kpa.end(),
                                      [&](double v) { return std::fabs(v - t.sigma3_kpa) < 1e-9; });
    if (pressure && (kind == StageKind::kValidation || kind == StageKind::kBridge ||
                     (kind == StageKind::kClay && t.layers == 0) ||
                     (kind == StageKind::kInterface && t.layers > 0)))
      s.tests.push_back(t);
  }
  if (s.tests.empty())
    throw std::invalid_argument(
        "the lab data " + lab.source + " has no " +
        (kind == StageKind::kClay        ? std::string("plain-soil tests (layers = 0)")
         : kind == StageKind::kInterface ? std::string("reinforced tests (layers > 0)")
                                         : std::string("tests at the stage's pressures")) +
        ", which stage '" + stage +
        "' fits; add them to the file or leave the stage out with "
        "--stages");
  return s;
}

bool PeakOrderKept(const std::vector<TestFit>& fits) {
  for (const auto& a : fits)
    for (const auto& b : fits)
      if (a.sigma3_kpa == b.sigma3_kpa && a.layers < b.layers &&
          (a.peak_lab_kpa < b.peak_lab_kpa) != (a.peak_sim_kpa < b.peak_sim_kpa))
        return false;
  return true;
}

FitStageOutput RunFitStage(const FitStageInput& in, ModelEvaluator& evaluator,
                           const CalibrationLog& log) {
  const CalibrationConfig& config = *in.config;
  const StageConfig& st = *in.stage;
  const auto ts = std::chrono::steady_clock::now();
  const RunnerStats before = evaluator.stats();
  FitStageOutput out;
  CalibrationStageSummary& ss = out.summary;
  ss.name = st.name;
  ss.free = st.free;
  ParameterSpace space = in.space;
  space.SetFree(st.free);
  std::string err;
  if (!space.IsValid(&err)) throw std::invalid_argument("stage " + st.name + ": " + err);
  const bool tensile = st.kind == StageKind::kGeogrid;
  const LabData tests = tensile ? LabData{} : StageTests(*in.lab, st);
  const std::vector<uint64_t>& seeds =
      st.packing_seeds.empty() ? config.packing_seeds : st.packing_seeds;
  const int expected = ExpectedEvaluations(st.optimizer, space.FreeCount());
  int stage_evals = 0;
  double dem_time = 0;
  int dem_evals = 0;

  ParameterSpace probe = space;
  auto evaluate = [&](const std::vector<std::vector<double>>& pts) {
    std::vector<DemRequest> rq;
    std::vector<size_t> first;
    for (const auto& u : pts) {
      probe.SetFreeValues(probe.FromUnit(u));
      first.push_back(rq.size());
      if (tensile) {
        rq.push_back(TensileRequest(probe));
      } else {
        for (auto& r : Requests(config, probe, in.packing_clay, tests, seeds, config.scale))
          rq.push_back(r);
      }
    }
    const size_t ran_before = evaluator.stats().dem_runs;
    const auto tb = std::chrono::steady_clock::now();
    const std::vector<DemResult> runs = evaluator.Run(rq);
    if (evaluator.stats().dem_runs > ran_before) {
      dem_time += Since(tb);
      dem_evals += static_cast<int>(pts.size());
    }
    std::vector<PointEvaluation> pe_out(pts.size());
    for (size_t i = 0; i < pts.size(); ++i) {
      PointEvaluation& pe = pe_out[i];
      const size_t n = tensile ? 1 : tests.tests.size() * seeds.size();
      std::vector<DemResult> mine(runs.begin() + first[i], runs.begin() + first[i] + n);
      pe.error = FirstRunError(mine.begin(), mine.end());
      pe.ok = pe.error.empty();
      if (!pe.ok) continue;
      try {
        ObjectiveResult obj;
        if (tensile) {
          AddTensileTerms(*in.tensile, {mine[0].peak, mine[0].strain_at_peak},
                          config.objective.weights, &obj);
        } else {
          obj = CompareCurves(tests, MeanCurves(tests, mine, seeds.size()), config.objective);
        }
        pe.residuals = obj.residuals;
        pe.objective = obj.value;
      } catch (const std::exception& e) {
        pe.ok = false;
        pe.error = e.what();
      }
    }
    return pe_out;
  };
  auto on_point = [&](const OptimizerTrace& t, double best) {
    ++stage_evals;
    HistoryRow h;
    h.stage = st.name;
    h.phase = t.phase;
    h.evaluation = in.history_offset + static_cast<int>(out.history.size()) + 1;
    ParameterSpace s = space;
    s.SetFreeValues(s.FromUnit(t.unit));
    for (const auto& p : s.parameters()) h.values.push_back(p.value);
    h.objective = t.objective;
    h.best = best;
    h.ok = t.ok;
    out.history.push_back(h);
    const double per = dem_evals > 0 ? dem_time / dem_evals : 0;
    const double left = per * std::max(0, expected - stage_evals);
    Say(log, Format("stage %-10s evaluation %3d/~%d (%s) objective %.5g, best %.5g, "
                    "%.1f s/evaluation, ~%.0f s left in stage",
                    st.name.c_str(), stage_evals, expected, t.phase.c_str(), t.objective, best, per,
                    left));
  };
  Say(log, Format("stage %s: %zu free parameter(s), %s", st.name.c_str(), space.FreeCount(),
                  tensile ? "geogrid tensile target"
                          : (std::to_string(tests.tests.size()) + " recorded test(s)").c_str()));
  const OptimizerSummary os =
      Minimize(evaluate, space.ToUnit(space.FreeValues()), st.optimizer, on_point);
  if (os.best_unit.empty() && space.FreeCount() > 0)
    throw std::runtime_error("stage " + st.name + ": no evaluation succeeded");
  if (space.FreeCount() > 0) space.SetFreeValues(space.FromUnit(os.best_unit));
  if (std::isnan(os.start_objective) && os.best_unit.empty())
    throw std::runtime_error("stage " + st.name + ": the DEM runs failed");
  // Noise probe: the objective at the best point moved by 1e-9 of every
  // range. Under common random numbers such a change only perturbs the
  // trajectory (DEM is chaotic), so the spread is the objective's noise
  // floor, the scale below which the optimiser cannot tell points apart.
  if (space.FreeCount() > 0 && config.noise_probes > 0 && !tensile) {
    std::vector<std::vector<double>> probes;
    for (int k = 0; k < config.noise_probes; ++k) {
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
    Say(log, Format("stage %s: objective noise s.d. %.3g (%zu probes)", st.name.c_str(),
                    ss.objective_noise_sd, f.size() - 1));
  }
  // The stage's fits at its best point (served from the journal).
  if (tensile) {
    ss.tensile = true;
    ss.tensile_run = evaluator.Run({TensileRequest(space)})[0];
  } else {
    const auto runs =
        evaluator.Run(Requests(config, space, in.packing_clay, tests, seeds, config.scale));
    for (const auto& r : runs)
      if (!r.ok) throw std::runtime_error("stage " + st.name + ": " + r.error);
    ss.fits = CompareCurves(tests, MeanCurves(tests, runs, seeds.size()), config.objective).tests;
    if (st.kind == StageKind::kValidation) {
      out.validation = ss.fits;
      out.peak_order_kept = PeakOrderKept(ss.fits);
    }
  }
  ss.evaluations = os.evaluations;
  ss.objective_start = os.start_objective;
  ss.objective = os.best_unit.empty() ? os.start_objective : os.best_objective;
  ss.global_message = os.global_message;
  ss.local_message = os.local_message;
  ss.dem_runs = evaluator.stats().dem_runs - before.dem_runs;
  ss.journal_hits = evaluator.stats().journal_hits - before.journal_hits;
  ss.wall_time_s = Since(ts);
  space.SetFree({});
  out.space = space;
  Say(log, Format("stage %s done: objective %.5g -> %.5g in %d evaluations, %zu DEM "
                  "runs (%zu from the journal), %.0f s",
                  st.name.c_str(), ss.objective_start, ss.objective, ss.evaluations, ss.dem_runs,
                  ss.journal_hits, ss.wall_time_s));
  return out;
}

RobustnessOutput RunRobustness(const CalibrationConfig& config, const LabData& lab,
                               const ParameterSpace& space, const MicroParameters& packing_clay,
                               ModelEvaluator& evaluator, const CalibrationLog& log) {
  RobustnessOutput out;
  if (config.robustness_seeds.empty()) return out;
  LabData tests = lab;
  tests.tests.clear();
  for (const auto& t : lab.tests)
    if (config.robustness_sigma3_kpa.empty() ||
        std::any_of(config.robustness_sigma3_kpa.begin(), config.robustness_sigma3_kpa.end(),
                    [&](double s) { return std::fabs(s - t.sigma3_kpa) < 1e-9; }))
      tests.tests.push_back(t);
  if (tests.tests.empty()) return out;
  std::vector<uint64_t> seeds = {config.packing_seeds[0]};
  for (uint64_t s : config.robustness_seeds) seeds.push_back(s);
  const std::vector<DemRequest> rq =
      Requests(config, space, packing_clay, tests, seeds, config.scale);
  Say(log, Format("robustness: %zu tests on %zu other packing seeds", tests.tests.size(),
                  config.robustness_seeds.size()));
  const auto runs = evaluator.Run(rq);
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
    out.rows.push_back(row);
  }
  const std::string failed = FirstRunError(runs.begin(), runs.end());
  if (!failed.empty()) {
    // The peaks of the runs that went through are still reported above.
    // Said even when the caller asked for quiet (it is a result).
    std::fprintf(stderr, "robustness: a run failed (%s); no packing-mean fit\n", failed.c_str());
    return out;
  }
  out.packing_mean =
      CompareCurves(tests, MeanCurves(tests, runs, seeds.size()), config.objective).tests;
  out.packing_mean_seeds = seeds.size();
  out.packing_mean_order_kept = PeakOrderKept(out.packing_mean);
  return out;
}

FullScaleOutput RunFullScale(const CalibrationConfig& config, const LabData& lab,
                             const ParameterSpace& space, const MicroParameters& packing_clay,
                             ModelEvaluator& evaluator, const CalibrationLog& log) {
  LabData tests = lab;
  tests.tests.clear();
  for (const auto& t : lab.tests)
    if (std::fabs(t.sigma3_kpa - config.full_scale_sigma3_kpa) < 1e-9 &&
        std::find(config.full_scale_layers.begin(), config.full_scale_layers.end(), t.layers) !=
            config.full_scale_layers.end())
      tests.tests.push_back(t);
  if (tests.tests.empty())
    throw std::invalid_argument("stage fullscale: the lab data has no test at sigma3 = " +
                                std::to_string(config.full_scale_sigma3_kpa) +
                                " kPa with the layer counts of full_scale_layers");
  Say(log,
      Format("stage fullscale: %zu test(s) at scale %g", tests.tests.size(), config.full_scale));
  const auto ts = std::chrono::steady_clock::now();
  const RunnerStats before = evaluator.stats();
  std::vector<DemRequest> rq =
      Requests(config, space, packing_clay, tests, {config.packing_seeds[0]}, config.full_scale);
  for (DemRequest& r : rq) r.loading_ramp_strain = config.full_scale_loading_ramp;
  const auto runs = evaluator.Run(rq);
  for (const auto& r : runs)
    if (!r.ok) throw std::runtime_error("stage fullscale: " + r.error);
  FullScaleOutput out;
  const ObjectiveResult obj = CompareCurves(tests, MeanCurves(tests, runs, 1), config.objective);
  out.fits = obj.tests;
  out.particles = runs[0].particles;
  CalibrationStageSummary& ss = out.summary;
  ss.name = "fullscale";
  ss.evaluations = 1;
  ss.fits = out.fits;
  ss.dem_runs = evaluator.stats().dem_runs - before.dem_runs;
  ss.journal_hits = evaluator.stats().journal_hits - before.journal_hits;
  ss.wall_time_s = Since(ts);
  ss.objective_start = ss.objective = obj.value;
  return out;
}

namespace {
// The bridge's default free list: what the clay and interface stages that
// ran before it freed (the geogrid strip's tensile test does not depend on
// the soil's scale), the grid-soil friction only with reinforced tests.
std::vector<std::string> BridgeFree(const CalibrationConfig& config, const StageConfig& st,
                                    const std::vector<std::string>& before, const LabData& tests) {
  if (!st.free.empty()) return st.free;
  bool reinforced = false;
  for (const auto& t : tests.tests) reinforced = reinforced || t.layers > 0;
  std::vector<std::string> free;
  for (const auto& name : before) {
    const auto it = config.stage.find(name);
    if (it == config.stage.end()) continue;
    const StageKind k = it->second.kind;
    if (k != StageKind::kClay && k != StageKind::kInterface) continue;
    for (const auto& p : it->second.free) {
      if (p == "interface.grid_soil_friction" && !reinforced) continue;
      if (std::find(free.begin(), free.end(), p) == free.end()) free.push_back(p);
    }
  }
  return free;
}
}  // namespace

std::vector<CheapSample> CheapSamples(const CalibrationConfig& config,
                                      const std::vector<std::string>& before,
                                      const std::vector<HistoryRow>& history,
                                      const ParameterSpace& space) {
  std::vector<std::string> clay;
  for (const auto& name : before) {
    const auto it = config.stage.find(name);
    if (it != config.stage.end() && it->second.kind == StageKind::kClay) clay.push_back(name);
  }
  std::vector<size_t> index;  // of each free parameter in a history row
  const auto& all = space.parameters();
  for (const auto& name : space.FreeNames())
    for (size_t i = 0; i < all.size(); ++i)
      if (all[i].name == name) index.push_back(i);
  std::vector<CheapSample> out;
  if (clay.empty() || index.size() != space.FreeCount()) return out;
  for (const HistoryRow& h : history) {
    if (std::find(clay.begin(), clay.end(), h.stage) == clay.end() || !h.ok ||
        h.values.size() != all.size())
      continue;
    std::vector<double> v;
    for (size_t i : index) v.push_back(h.values[i]);
    out.push_back({space.ToUnit(v), h.objective});
  }
  return out;
}

BridgeOutput RunBridge(const CalibrationConfig& config, const StageConfig& st,
                       const std::vector<std::string>& stages_before,
                       const std::vector<HistoryRow>& history, const LabData& lab,
                       const ParameterSpace& start, const MicroParameters& packing_clay,
                       ModelEvaluator& evaluator, const CalibrationLog& log) {
  const auto ts = std::chrono::steady_clock::now();
  const RunnerStats before = evaluator.stats();
  BridgeOutput out;
  out.cheap_scale = config.scale;
  out.target_scale = config.target_scale;
  out.interval_level = st.bridge.interval_level;
  const LabData tests = StageTests(lab, st);
  ParameterSpace space = start;
  space.SetFree(BridgeFree(config, st, stages_before, tests));
  // The start's unit coordinates map back to the cheap values bit for bit,
  // so the bridge's start runs are the cheap stages' (journal hits).
  space.PinFreeValues();
  if (space.FreeCount() == 0)
    throw std::invalid_argument("stage " + st.name +
                                ": no free parameter to bridge (no clay or interface stage ran "
                                "before it); run those first or list the parameters under "
                                "[stages." +
                                st.name + "] free");
  const std::vector<double> cheap_values = space.FreeValues();
  const double target_rate =
      config.target_inertial_number > 0 ? config.target_inertial_number : config.inertial_number;
  ParameterSpace probe = space;
  auto fits_of = [&](const std::vector<DemResult>& runs, size_t seeds) {
    return CompareCurves(tests, MeanCurves(tests, runs, seeds), config.objective);
  };
  // Wall time in this process, and the runs' own times (also of the runs a
  // resumed calibration takes from its journal: the bridge's cost over all
  // its sessions).
  double cheap_time = 0, target_time = 0, cheap_run_time = 0, target_run_time = 0;
  size_t cheap_made = 0, target_made = 0;
  auto run = [&](const std::vector<DemRequest>& rq, double* time, double* run_time, size_t* made) {
    const size_t n0 = evaluator.stats().dem_runs;
    const auto t0 = std::chrono::steady_clock::now();
    auto runs = evaluator.Run(rq);
    *time += Since(t0);
    *made += evaluator.stats().dem_runs - n0;
    for (const DemResult& r : runs) *run_time += r.wall_time_s;
    return runs;
  };
  auto target_requests = [&](const ParameterSpace& sp, const std::vector<uint64_t>& seed) {
    const TestRunSettings set{config.target_scale, config.strain, target_rate, packing_clay,
                              config.full_scale_loading_ramp};
    return TestRequests(tests, seed, ParamsFromSpace(sp), EffectsFromSpace(sp), set);
  };
  const size_t per_point_cheap = tests.tests.size() * config.packing_seeds.size();
  ScaleBridgeProblem problem;
  problem.start_unit = space.ToUnit(cheap_values);
  for (const TriaxialRecord& t : tests.tests)
    problem.blocks.push_back(ResidualsPerTest(t, config.objective));
  problem.cheap_samples = CheapSamples(config, stages_before, history, space);
  problem.cheap = [&](const std::vector<std::vector<double>>& pts) {
    std::vector<DemRequest> rq;
    for (const auto& u : pts) {
      probe.SetFreeValues(probe.FromUnit(u));
      for (auto& r :
           Requests(config, probe, packing_clay, tests, config.packing_seeds, config.scale))
        rq.push_back(r);
    }
    Say(log,
        Format("stage %s: %zu runs at the cheap scale %g (a Jacobian, the valley probe or a cheap "
               "valley's descent)",
               st.name.c_str(), rq.size(), config.scale));
    const auto runs = run(rq, &cheap_time, &cheap_run_time, &cheap_made);
    std::vector<PointEvaluation> pe(pts.size());
    for (size_t i = 0; i < pts.size(); ++i) {
      std::vector<DemResult> mine(runs.begin() + i * per_point_cheap,
                                  runs.begin() + (i + 1) * per_point_cheap);
      pe[i].error = FirstRunError(mine.begin(), mine.end());
      pe[i].ok = pe[i].error.empty();
      if (!pe[i].ok) continue;
      const ObjectiveResult obj = fits_of(mine, config.packing_seeds.size());
      pe[i].residuals = obj.residuals;
      pe[i].objective = obj.value;
    }
    return pe;
  };
  const std::vector<uint64_t> seeds[2] = {config.TargetPathSeeds(), config.TargetReplicateSeeds()};
  const size_t k_target = seeds[0].size();
  problem.noise_scale = std::sqrt((static_cast<double>(k_target) + 1) / 2);
  problem.target = [&](const std::vector<TargetPoint>& pts) {
    std::vector<DemRequest> rq;
    for (const auto& p : pts) {
      probe.SetFreeValues(probe.FromUnit(p.unit));
      for (auto& r : target_requests(probe, seeds[p.replica])) rq.push_back(r);
    }
    const auto runs = run(rq, &target_time, &target_run_time, &target_made);
    out.target_runs += rq.size();
    const size_t n = tests.tests.size() * k_target;
    std::vector<PointEvaluation> pe(pts.size());
    for (size_t i = 0; i < pts.size(); ++i) {
      std::vector<DemResult> mine(runs.begin() + i * n, runs.begin() + (i + 1) * n);
      pe[i].error = FirstRunError(mine.begin(), mine.end());
      pe[i].ok = pe[i].error.empty();
      if (!pe[i].ok) continue;
      if (out.target_particles == 0) out.target_particles = mine[0].particles;
      const ObjectiveResult obj = fits_of(mine, k_target);
      pe[i].residuals = obj.residuals;
      pe[i].objective = obj.value;
    }
    return pe;
  };
  Say(log,
      Format("stage %s: %zu free parameter(s), %zu recorded test(s), scale %g -> %g, at "
             "most %d target evaluations (%zu runs each)",
             st.name.c_str(), space.FreeCount(), tests.tests.size(), config.scale,
             config.target_scale, st.bridge.max_target_evaluations, tests.tests.size() * k_target));
  auto progress = [&](const BridgeIteration& it) {
    Say(log, Format("stage %s target evaluation %d/%d (%s): objective %.5g (predicted %.5g), "
                    "trust radius %.3g, %.0f s of run time at the target scale so far (%.0f s of "
                    "it in this process)",
                    st.name.c_str(), it.target_evaluation, st.bridge.max_target_evaluations,
                    it.note.c_str(), it.objective, it.predicted, it.radius, target_run_time,
                    target_time));
  };
  out.numerics = BridgeScales(problem, st.bridge, progress);
  const ScaleBridgeSummary& b = out.numerics;
  space.SetFreeValues(space.FromUnit(b.best_unit));
  // The fits (served from the journal: every point here already ran).
  probe.SetFreeValues(probe.FromUnit(problem.start_unit));
  out.cheap_start = fits_of(evaluator.Run(Requests(config, probe, packing_clay, tests,
                                                   config.packing_seeds, config.scale)),
                            config.packing_seeds.size())
                        .tests;
  out.target_start = fits_of(evaluator.Run(target_requests(probe, seeds[0])), k_target).tests;
  out.target = fits_of(evaluator.Run(target_requests(space, seeds[0])), k_target).tests;
  const std::vector<std::string> names = space.FreeNames();
  for (size_t i = 0; i < names.size(); ++i) {
    const CalibrationParameter* cp = space.Find(names[i]);
    const BridgeParameterInterval& iv = b.intervals[i];
    BridgedParameter bp;
    bp.name = names[i];
    bp.unit = cp->unit;
    bp.cheap_value = cheap_values[i];
    bp.value = cp->value;
    std::vector<double> u = b.best_unit;
    u[i] = iv.low_unit;
    bp.low = space.FromUnit(u)[i];
    u[i] = iv.high_unit;
    bp.high = space.FromUnit(u)[i];
    bp.dof = iv.dof;
    bp.determined = iv.determined;
    bp.covers_other_valley = iv.covers_other_valley;
    out.parameters.push_back(bp);
  }
  for (const BridgeAlternative& a : b.alternatives)
    out.alternatives.push_back({space.FromUnit(a.unit), a.objective, a.within_noise});
  for (size_t k : b.probed) out.probed.push_back(names[k]);
  for (const auto& v : b.cheap_valleys) out.cheap_valleys.push_back(space.FromUnit(v));
  out.chosen_valley = b.chosen_valley;
  // The valley probe made the intervals marginal over the parameters it ran.
  std::vector<std::string> undetermined;
  for (size_t i = 0; i < out.parameters.size(); ++i)
    if (!out.parameters[i].determined &&
        std::find(b.probed.begin(), b.probed.end(), i) == b.probed.end())
      undetermined.push_back(out.parameters[i].name);
  for (auto& bp : out.parameters)
    if (bp.determined) bp.conditional_on = undetermined;
  out.target_wall_time_s = target_time;
  out.target_run_time_s = target_run_time;
  out.cheap_run_time_s = cheap_run_time;
  out.cheap_wall_time_s = cheap_time;
  out.target_runs_made = target_made;
  out.cheap_runs_made = cheap_made;
  CalibrationStageSummary& ss = out.summary;
  ss.name = st.name;
  ss.free = names;
  ss.evaluations = b.target_evaluations;
  ss.objective_start = b.objective_start;
  ss.objective = b.objective_best;
  ss.objective_noise_sd = b.objective_noise_sd;
  ss.local_message = b.message;
  ss.fits = out.target;
  ss.dem_runs = evaluator.stats().dem_runs - before.dem_runs;
  ss.journal_hits = evaluator.stats().journal_hits - before.journal_hits;
  ss.wall_time_s = Since(ts);
  space.SetFree({});
  out.space = space;
  Say(log, Format("stage %s done: target-scale objective %.5g -> %.5g (noise s.d. %.3g) in %d "
                  "target evaluations (%zu runs, %zu made), %s; %.0f s",
                  st.name.c_str(), b.objective_start, b.objective_best, b.objective_noise_sd,
                  b.target_evaluations, out.target_runs, target_made, b.message.c_str(),
                  ss.wall_time_s));
  return out;
}

CalibrationSummary Calibrate(const CalibrationConfig& config, const LabData& lab,
                             const TensileTarget& tensile,
                             const std::vector<std::string>& stage_list, ModelEvaluator& evaluator,
                             const CalibrationLog& log,
                             const std::function<void(const CalibrationSummary&)>& stage_done) {
  std::string err;
  if (!config.IsValid(&err)) throw std::invalid_argument(config.source + ": " + err);
  const auto t0 = std::chrono::steady_clock::now();
  const std::vector<std::string>& stages = stage_list.empty() ? config.stages : stage_list;
  // Check every stage before the first run: a bad stage late in the list
  // must not waste the ones before it.
  for (const auto& name : stages) {
    CheckStageName(config, name);
    const StageConfig& st = config.stage.at(name);
    if (st.kind == StageKind::kClay || st.kind == StageKind::kInterface ||
        st.kind == StageKind::kBridge)
      StageTests(lab, st);
  }
  CalibrationSummary summary;
  summary.start = config.space;
  // Packings come from the start's clay (common random numbers).
  const MicroParameters packing_clay = ParamsFromSpace(config.space).clay;
  ParameterSpace space = config.space;
  for (const auto& name : stages) {
    const StageConfig& st = config.stage.at(name);
    const size_t batches_before = evaluator.stats().batches.size();
    if (st.kind == StageKind::kBridge) {
      const std::vector<std::string> before(stages.begin(), stages.begin() + summary.stages.size());
      BridgeOutput b =
          RunBridge(config, st, before, summary.history, lab, space, packing_clay, evaluator, log);
      space = b.space;
      summary.stages.push_back(b.summary);
      summary.bridge = std::move(b);
      summary.bridged = true;
    } else if (st.kind == StageKind::kFullScale) {
      FullScaleOutput f = RunFullScale(config, lab, space, packing_clay, evaluator, log);
      summary.full_scale = f.fits;
      summary.full_scale_particles = f.particles;
      summary.stages.push_back(f.summary);
    } else {
      FitStageInput in;
      in.config = &config;
      in.stage = &st;
      in.lab = &lab;
      in.tensile = &tensile;
      in.space = space;
      in.packing_clay = packing_clay;
      in.history_offset = static_cast<int>(summary.history.size());
      FitStageOutput f = RunFitStage(in, evaluator, log);
      space = f.space;
      summary.history.insert(summary.history.end(), f.history.begin(), f.history.end());
      summary.evaluations += f.summary.evaluations;
      summary.stages.push_back(f.summary);
      if (st.kind == StageKind::kValidation) {
        summary.validation = f.validation;
        summary.peak_order_kept = f.peak_order_kept;
        RobustnessOutput r = RunRobustness(config, lab, space, packing_clay, evaluator, log);
        if (!config.robustness_seeds.empty()) {
          summary.robustness = r.rows;
          if (!r.packing_mean.empty()) {
            summary.packing_mean = r.packing_mean;
            summary.packing_mean_seeds = r.packing_mean_seeds;
            summary.packing_mean_order_kept = r.packing_mean_order_kept;
          }
        }
      }
    }
    {
      const RunnerStats rs = evaluator.stats();
      const std::vector<std::vector<double>> mine(rs.batches.begin() + batches_before,
                                                  rs.batches.end());
      CalibrationStageSummary& ss = summary.stages.back();
      ss.batches = mine.size();
      for (const auto& b : mine)
        for (double t : b) ss.run_time_s += t;
      const int cores = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
      ss.estimated_wall_s_here = EstimatedWallTime(mine, cores);
      for (int r : kRankEstimates)
        ss.estimated_wall_s_on_ranks.push_back(EstimatedWallTime(mine, r - 1));
      if (!ss.free.empty()) {
        ParameterSpace fitted = space;
        fitted.SetFree(ss.free);
        ss.compensation = CompensationFlags(fitted);
        for (const auto& c : ss.compensation)
          Say(log, "stage " + ss.name + ": " + c.parameter + " = " + Format("%.4g", c.value) +
                       " is " + c.reason +
                       "; it may stand in for physics the model leaves out (demcal diagnose "
                       "tests which)");
      }
    }
    summary.calibrated = space;
    summary.wall_time_s = Since(t0);
    summary.dem_runs = evaluator.stats().dem_runs;
    summary.resumed_dem_runs = evaluator.stats().resumed_runs;
    summary.resumed_run_time_s = evaluator.stats().resumed_run_time_s;
    if (stage_done) stage_done(summary);
  }
  return summary;
}

}  // namespace demcal
