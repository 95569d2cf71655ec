#include "dem_runner.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <memory>
#include <mutex>
#include <set>
#include <sstream>
#include <stdexcept>
#include <thread>

#include "kernel/physics_version.h"
#include "kernel/stop_request.h"
#include "kernel/tensile_protocol.h"
#include "kernel/triaxial_protocol.h"
#include "runs/executor/append_journal.h"
#include "runs/executor/packing_cache.h"
#include "runs/executor/rank_dispatch.h"
#include "runs/executor/run_pool.h"
#include "runs/executor/triaxial_setup.h"

namespace demcal {

namespace {
const char* kMagic = "# demcal calibration journal v1";
const char* kHeader =
    "key,kind,sigma3_kPa,layers,seed,status,wall_time_s,peak,strain_at_peak,"
    "peak_grid_tension_kN_per_m,max_inertial_number,particles,points,strain...,value...,"
    "radius_m,volumetric_points,volumetric...,error";

void Describe(std::ostringstream& s, const char* section, const MicroParameters& m) {
  for (const auto& p : MicroParameterTable())
    if (p.WrittenFor(m)) s << section << "." << p.name << "=" << m.*p.field << "\n";
}

// Resamples (x, y) at n points evenly over [x0, xn].
void Resample(const std::vector<double>& x, const std::vector<double>& y, int n,
              std::vector<double>* xs, std::vector<double>* ys) {
  xs->clear();
  ys->clear();
  if (x.size() < 2) {
    *xs = x;
    *ys = y;
    return;
  }
  size_t k = 1;
  for (int i = 0; i < n; ++i) {
    const double xq = x.front() + (x.back() - x.front()) * i / (n - 1);
    while (k + 1 < x.size() && x[k] < xq) ++k;
    const double t =
        x[k] > x[k - 1] ? std::clamp((xq - x[k - 1]) / (x[k] - x[k - 1]), 0.0, 1.0) : 1.0;
    xs->push_back(xq);
    ys->push_back(y[k - 1] + t * (y[k] - y[k - 1]));
  }
}
}  // namespace

std::string RunKey(const DemRequest& rq, const std::string& packing_key) {
  const DemRunKind kind = rq.kind;
  const auto& params = rq.params;
  std::ostringstream s;
  s.precision(17);
  s << (kind == DemRunKind::kTensile ? "tensile" : "triaxial") << PhysicsVersionTag() << "\n";
  // Only when not the default, so keys of runs without it are as before.
  const bool ribs = params.grid_rib_radius != kDefaultGridRibRadius;
  if (kind == DemRunKind::kTensile) {
    Describe(s, "geogrid", params.geogrid);
    if (ribs) s << "rib_radius=" << params.grid_rib_radius << "\n";
  } else {
    s << rq.sigma3_kpa << "," << rq.layers << "," << rq.seed << "," << rq.scale << "," << rq.strain
      << "," << rq.inertial_number << "\n";
    if (rq.loading_ramp_strain != 0) s << "loading_ramp=" << rq.loading_ramp_strain << "\n";
    Describe(s, "clay", params.clay);
    // What the packing depends on (its own key: porosity and density of
    // packing_clay, not its stiffness or friction), so runs on the same
    // packing share keys whatever start values a calibration had.
    s << packing_key << "\n";
    if (rq.layers > 0) {
      Describe(s, "geogrid", params.geogrid);
      s << "grid_soil_friction=" << params.grid_soil_friction << "\n";
      if (ribs) s << "rib_radius=" << params.grid_rib_radius << "\n";
    }
    // A plain test runs without the geogrid-only effects (RunDemRequest), so
    // they are not part of its key: the diagnosis's fingerprint of such an
    // effect on a plain test is then the base run, not a second run.
    for (const auto& e : EffectsActingOn(rq.effects, rq.layers)) {
      s << "effect " << e.name;
      for (const auto& [k, v] : e.values) s << " " << k << "=" << v;
      s << "\n";
    }
  }
  return TextHash(s.str());
}

std::string RunKey(const DemRequest& rq) {
  return RunKey(rq, rq.kind == DemRunKind::kTriaxial
                        ? PackingOptionsFor(rq.packing_clay, rq.scale, rq.seed, 1).Key()
                        : std::string());
}

TriaxialRun TriaxialRunFor(const DemRequest& rq) {
  std::string err;
  if (!rq.params.clay.IsValid(&err)) throw std::invalid_argument("[clay] " + err);
  if (!rq.params.geogrid.IsValid(&err)) throw std::invalid_argument("[geogrid] " + err);
  CurveRunSpec spec;
  spec.sigma3_kpa = rq.sigma3_kpa;
  spec.strain = rq.strain;
  spec.layers = rq.layers;
  spec.scale = rq.scale;
  spec.seed = rq.seed;
  TriaxialRun run =
      CurveRunFor(rq.params, EffectsActingOn(rq.effects, rq.layers), rq.packing_clay, spec);
  run.test.target_inertial_number = rq.inertial_number;
  run.test.loading_ramp_strain = rq.loading_ramp_strain;
  return run;
}

DemResult RunDemRequest(const DemRequest& rq, const std::string& cache_dir, int threads,
                        const ProgressFn& progress) {
  return RunDemRequest(rq, nullptr, cache_dir, threads, progress);
}

DemResult RunDemRequest(const DemRequest& rq, const TriaxialRun* prepared,
                        const std::string& cache_dir, int threads, const ProgressFn& progress) {
  const auto t0 = std::chrono::steady_clock::now();
  DemResult out;
  try {
    if (rq.kind == DemRunKind::kTensile) {
      std::string err;
      if (!rq.params.clay.IsValid(&err)) throw std::invalid_argument("[clay] " + err);
      if (!rq.params.geogrid.IsValid(&err)) throw std::invalid_argument("[geogrid] " + err);
      TensileOptions o;
      o.grid = GridFor(rq.params);
      o.system.threads = threads;
      const TensileResult r = RunTensileTest(rq.params.geogrid, o);
      std::vector<double> e, t;
      for (const auto& p : r.curve) {
        e.push_back(p.strain);
        t.push_back(p.tension_kn_per_m);
      }
      Resample(e, t, 61, &out.strain, &out.value);
      out.peak = r.ultimate_tension_kn_per_m;
      out.strain_at_peak = r.strain_at_ultimate;
      out.particles = r.particles;
    } else {
      TriaxialRun run = prepared ? *prepared : TriaxialRunFor(rq);
      run.SetThreads(threads);
      const TriaxialResult r = RunTriaxial(run, cache_dir, progress);
      std::vector<double> e, q, ev;
      for (const auto& p : r.curve) {
        e.push_back(p.axial_strain);
        q.push_back(p.deviator_stress / 1e3);
        ev.push_back(p.volumetric_strain);
      }
      // Start the curve at the origin: the lab curves do, and the first
      // recorded DEM point sits one record interval in.
      if (!e.empty() && e.front() > 0) {
        e.insert(e.begin(), 0.0);
        q.insert(q.begin(), 0.0);
        ev.insert(ev.begin(), 0.0);
      }
      Resample(e, q, 76, &out.strain, &out.value);
      std::vector<double> strain_again;
      Resample(e, ev, 76, &strain_again, &out.volumetric);
      out.radius_m = r.specimen_diameter / 2;
      out.peak = r.peak_deviator / 1e3;
      out.strain_at_peak = r.axial_strain_at_peak;
      out.peak_grid_tension_kn_per_m = r.peak_grid_tension / 1e3;
      out.max_inertial_number = r.max_inertial_number;
      out.particles = r.particles;
    }
    out.ok = true;
  } catch (const StopRequestedError&) {
    throw;  // not a failed run: nothing is journaled for it
  } catch (const std::exception& e) {
    out.ok = false;
    out.error = e.what();
  }
  out.wall_time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return out;
}

namespace {
// One journal line (Run() writes them) back into its key and result;
// false for a line that is not complete.
bool ParseRunLine(const std::string& line, std::string* key, DemResult* out) {
  const auto c = SplitCells(line);
  if (c.size() < 14) return false;
  DemResult r;
  r.ok = c[5] == "ok";
  r.wall_time_s = std::strtod(c[6].c_str(), nullptr);
  r.peak = std::strtod(c[7].c_str(), nullptr);
  r.strain_at_peak = std::strtod(c[8].c_str(), nullptr);
  r.peak_grid_tension_kn_per_m = std::strtod(c[9].c_str(), nullptr);
  r.max_inertial_number = std::strtod(c[10].c_str(), nullptr);
  r.particles = std::strtoul(c[11].c_str(), nullptr, 10);
  const size_t n = std::strtoul(c[12].c_str(), nullptr, 10);
  if (c.size() < 16 + 2 * n) return false;
  const size_t nv = std::strtoul(c[14 + 2 * n].c_str(), nullptr, 10);
  if (c.size() != 16 + 2 * n + nv) return false;
  for (size_t i = 0; i < n; ++i) {
    r.strain.push_back(std::strtod(c[13 + i].c_str(), nullptr));
    r.value.push_back(std::strtod(c[13 + n + i].c_str(), nullptr));
  }
  r.radius_m = std::strtod(c[13 + 2 * n].c_str(), nullptr);
  for (size_t i = 0; i < nv; ++i)
    r.volumetric.push_back(std::strtod(c[15 + 2 * n + i].c_str(), nullptr));
  r.error = c.back();
  r.from_journal = true;
  *key = c[0];
  *out = std::move(r);
  return true;
}

// A run's journal line (ParseRunLine reads it back exactly: numbers are
// written to round trip), also the text a rank sends a result as.
std::string RunLine(const std::string& key, const DemRequest& rq, const DemResult& r) {
  std::string line =
      key + "," + (rq.kind == DemRunKind::kTensile ? "tensile" : "triaxial") + "," +
      ExactNumber(rq.sigma3_kpa) + "," + std::to_string(rq.layers) + "," + std::to_string(rq.seed) +
      "," + (r.ok ? "ok" : "failed") + "," + ExactNumber(r.wall_time_s) + "," +
      ExactNumber(r.peak) + "," + ExactNumber(r.strain_at_peak) + "," +
      ExactNumber(r.peak_grid_tension_kn_per_m) + "," + ExactNumber(r.max_inertial_number) + "," +
      std::to_string(r.particles) + "," + std::to_string(r.strain.size());
  for (double v : r.strain) line += "," + ExactNumber(v);
  for (double v : r.value) line += "," + ExactNumber(v);
  line += "," + ExactNumber(r.radius_m) + "," + std::to_string(r.volumetric.size());
  for (double v : r.volumetric) line += "," + ExactNumber(v);
  return line + "," + CellText(r.error);
}

// Records of a batch's broadcast (journal lines hold no such byte).
constexpr char kRecordSeparator = '\x1e';

// Checked before the journal is opened, so a refused call leaves no file.
std::unique_ptr<AppendJournal> OpenRunJournal(const std::string& path, const std::string& hash,
                                              bool resume, bool retry_failed,
                                              const std::vector<std::string>& legacy) {
  if (retry_failed && !resume)
    throw std::invalid_argument(
        "--retry-failed reruns the failed runs of an earlier journal: give it with --resume");
  return std::make_unique<AppendJournal>(path, kMagic, hash, kHeader, resume, "calibration",
                                         legacy);
}
}  // namespace

DemRunner::DemRunner(const std::string& path, const std::string& hash, bool resume,
                     std::string cache_dir, int workers, int threads_per_run, bool retry_failed,
                     const std::vector<std::string>& legacy_hashes)
    : cache_dir_(cache_dir.empty() ? DefaultCacheDir() : std::move(cache_dir)),
      workers_(workers),
      threads_per_run_(threads_per_run) {
  // Under mpirun only rank 0 keeps the journal and decides what runs; the
  // other ranks run what it sends them (rank_dispatch.h).
  if (DistributedRanks() && RankIndex() > 0) return;
  journal_ = OpenRunJournal(path, hash, resume, retry_failed, legacy_hashes);
  for (const std::string& line : journal_->existing_lines()) {
    std::string key;
    DemResult r;
    if (!ParseRunLine(line, &key, &r)) continue;  // unreadable line: that run is redone
    // A later line of the same key (a retried run) replaces an earlier one.
    if (!r.ok && retry_failed) {
      done_.erase(key);
      continue;
    }
    done_[key] = r;
  }
}

size_t DemRunner::ImportRuns(const std::string& path) {
  if (!journal_) return 0;  // a worker rank: rank 0 serves the imported runs
  if (!std::filesystem::exists(path))
    throw std::invalid_argument("cannot read the run journal " + path +
                                " whose runs were to be reused; give an existing journal.csv");
  size_t offered = 0;
  // The configuration hash is not checked: a run's key stands for itself.
  std::vector<std::string> lines;
  try {
    lines = ReadJournalRuns(path, kMagic, kHeader, "run");
  } catch (const StaleJournalError& e) {
    // Its runs are another kernel's: none is this one's, so none is offered
    // (the runs are made here), which is said rather than refused.
    std::fprintf(stderr, "not reusing runs: %s\n", e.what());
    return 0;
  }
  for (const std::string& line : lines) {
    std::string key;
    DemResult r;
    if (!ParseRunLine(line, &key, &r) || !r.ok) continue;  // failed runs are not taken
    if (done_.count(key)) continue;
    imported_[key] = {line, r};
    ++offered;
  }
  return offered;
}

DemRunner::~DemRunner() = default;

namespace {
// A request's key and, for a triaxial one, its kernel inputs (built once:
// the key, the packing and the run read them). A request that cannot be
// built (an effect out of its bounds) carries the error instead and is a
// failed run.
struct PreparedRequest {
  std::string key, error;
  TriaxialRun run;
  bool triaxial = false;
};
PreparedRequest Prepare(const DemRequest& rq) {
  PreparedRequest p;
  if (rq.kind == DemRunKind::kTriaxial) {
    try {
      p.run = TriaxialRunFor(rq);
      p.key = RunKey(rq, p.run.packing.Key());
      p.triaxial = true;
      return p;
    } catch (const std::exception& e) {
      p.error = e.what();
    }
  }
  p.key = RunKey(rq);
  return p;
}
DemResult RunPrepared(const DemRequest& rq, const PreparedRequest& p, const std::string& cache_dir,
                      int threads, const ProgressFn& progress = {}) {
  if (!p.error.empty()) {
    DemResult r;
    r.error = p.error;
    return r;
  }
  return RunDemRequest(rq, p.triaxial ? &p.run : nullptr, cache_dir, threads, progress);
}
}  // namespace

void DemRunner::Finish(const std::string& key, DemResult r, const std::string& line) {
  journal_->Append(line);
  ++stats_.dem_runs;
  stats_.failed += !r.ok;
  stats_.run_time_s += r.wall_time_s;
  done_[key] = std::move(r);
}

std::vector<DemResult> DemRunner::RunAsWorkerRank(const std::vector<DemRequest>& requests) {
  DispatchToRanks({},
                  [&](size_t i) {
                    const PreparedRequest p = Prepare(requests[i]);
                    return RunLine(p.key, requests[i],
                                   RunPrepared(requests[i], p, cache_dir_, threads_per_run_));
                  },
                  {});
  std::string all;
  BroadcastText(&all);
  std::vector<DemResult> out;
  std::stringstream in(all);
  std::string line;
  while (std::getline(in, line, kRecordSeparator)) {
    std::string key;
    DemResult r;
    if (!ParseRunLine(line, &key, &r))
      throw std::runtime_error("rank " + std::to_string(RankIndex()) +
                               ": rank 0 broadcast an unreadable result");
    r.from_journal = false;
    out.push_back(std::move(r));
  }
  if (out.size() != requests.size())
    throw std::runtime_error("rank " + std::to_string(RankIndex()) + ": rank 0 broadcast " +
                             std::to_string(out.size()) + " results for a batch of " +
                             std::to_string(requests.size()) +
                             " (the ranks are out of step: a bug; rerun with --resume)");
  return out;
}

std::vector<DemResult> DemRunner::Run(const std::vector<DemRequest>& requests) {
  if (!journal_) return RunAsWorkerRank(requests);
  std::vector<std::string> keys;
  std::vector<size_t> pending;  // first request of each key not yet run
  std::set<std::string> queued;
  std::vector<PreparedRequest> prepared(requests.size());
  for (size_t i = 0; i < requests.size(); ++i) {
    prepared[i] = Prepare(requests[i]);
    keys.push_back(prepared[i].key);
    if (auto d = done_.find(keys[i]); d != done_.end()) {
      ++stats_.journal_hits;
      if (d->second.from_journal && resumed_used_.insert(keys[i]).second) {
        ++stats_.resumed_runs;
        stats_.resumed_run_time_s += d->second.wall_time_s;
      }
    } else if (auto m = imported_.find(keys[i]); m != imported_.end()) {
      journal_->Append(m->second.line);
      ++stats_.journal_hits;
      ++stats_.imported_runs;
      stats_.imported_run_time_s += m->second.result.wall_time_s;
      resumed_used_.insert(keys[i]);  // counted once, as imported
      done_[keys[i]] = std::move(m->second.result);
      imported_.erase(m);
    } else if (queued.insert(keys[i]).second) {
      pending.push_back(i);
    }
  }
  // Longest first, so the last runs of a batch are short and no core idles
  // long at its end: at a fixed inertial number the loading rate grows with
  // sqrt(sigma3), so a 50 kPa test takes about twice a 200 kPa one's steps.
  // Results are stored by key, so the order never changes them.
  auto expected_cost = [&](size_t i) {
    const DemRequest& rq = requests[i];
    if (rq.kind != DemRunKind::kTriaxial) return 0.0;
    // each layer adds ~20% (grid particles, settling round the ribs)
    return (1.0 + 0.2 * rq.layers) / std::sqrt(std::max(rq.sigma3_kpa, 1e-3));
  };
  std::stable_sort(pending.begin(), pending.end(),
                   [&](size_t a, size_t b) { return expected_cost(a) > expected_cost(b); });
  const int cores = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  // Few runs: give each more threads (results do not depend on the count).
  const int threads = std::max(threads_per_run_, cores / std::max<int>(1, pending.size()));
  // Packings first, one at a time with all cores, so workers never race to
  // generate the same one.
  std::set<std::string> packed;
  for (size_t i : pending) {
    if (!prepared[i].triaxial) continue;
    PackingOptions po = prepared[i].run.packing;
    po.threads = cores;
    if (packed.insert(po.Key()).second) LoadOrGeneratePacking(po, cache_dir_, {}, nullptr);
  }
  std::vector<DemResult> fresh(pending.size());
  const auto t0 = std::chrono::steady_clock::now();
  auto since = [&]() {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  };
  std::mutex print_mu;
  double last_print = 0;
  size_t finished = 0;
  if (DistributedRanks()) {
    DispatchToRanks(pending, {}, [&](size_t i, const std::string& line) {
      std::string key;
      DemResult r;
      if (!ParseRunLine(line, &key, &r) || key != keys[i])
        throw std::runtime_error("a rank sent a result that is not the run it was given (" +
                                 line.substr(0, 40) + "...)");
      r.from_journal = false;
      ++finished;
      if (verbose_)
        std::fprintf(stderr,
                     "           DEM runs of this batch on %d ranks: %zu/%zu done (%.0f s)\n",
                     RankCount() - 1, finished, pending.size(), since());
      Finish(keys[i], std::move(r), line);
    });
  } else {
    RunPool(
        pending.size(), PoolWorkers(workers_, threads, pending.size()),
        [&](size_t k) {
          const DemRequest& rq = requests[pending[k]];
          ProgressFn heartbeat;
          if (verbose_ && rq.kind == DemRunKind::kTriaxial) {
            auto last = std::make_shared<double>(0.0);
            heartbeat = [&, last, rq](const StageProgress& p) {
              std::lock_guard<std::mutex> lock(print_mu);
              if (since() - *last < 30) return;
              *last = since();
              std::fprintf(stderr,
                           "           run sigma3 %g kPa, %d layers, seed %llu: %s %.0f%%\n",
                           rq.sigma3_kpa, rq.layers, static_cast<unsigned long long>(rq.seed),
                           p.stage.c_str(), 100 * p.fraction);
            };
          }
          fresh[k] = RunPrepared(rq, prepared[pending[k]], cache_dir_, threads, heartbeat);
        },
        [&](size_t k) {
          ++finished;
          if (verbose_ && pending.size() > 1 &&
              (since() - last_print > 5 || finished == pending.size())) {
            std::lock_guard<std::mutex> lock(print_mu);
            last_print = since();
            std::fprintf(stderr,
                         "           DEM runs of this evaluation batch: %zu/%zu done (%.0f s)\n",
                         finished, pending.size(), since());
          }
          const size_t i = pending[k];
          Finish(keys[i], fresh[k], RunLine(keys[i], requests[i], fresh[k]));
        });
  }
  std::vector<DemResult> out;
  for (const auto& k : keys) out.push_back(done_.at(k));
  std::vector<double>& batch = stats_.batches.emplace_back();
  std::set<std::string> distinct;
  for (size_t i = 0; i < keys.size(); ++i)
    if (distinct.insert(keys[i]).second) batch.push_back(out[i].wall_time_s);
  if (DistributedRanks()) {
    // Every rank takes its next decision from the same results.
    std::string all;
    for (size_t i = 0; i < requests.size(); ++i)
      all += RunLine(keys[i], requests[i], out[i]) + kRecordSeparator;
    BroadcastText(&all);
  }
  return out;
}

}  // namespace demcal
