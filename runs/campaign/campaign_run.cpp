#include "campaign_run.h"

#include <fmt/format.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <stdexcept>
#include <thread>

#include "kernel/effects/effect.h"
#include "kernel/stop_request.h"
#include "kernel/tensile_protocol.h"
#include "kernel/triaxial_protocol.h"
#include "objectives/curve_metrics.h"
#include "runs/executor/packing_cache.h"
#include "runs/executor/triaxial_setup.h"

namespace demcal {

std::vector<RunInput> ExpandCampaign(const CampaignSpec& spec) {
  const UnitDesign design = spec.Design();
  std::vector<RunInput> runs;
  for (size_t r = 0; r < design.size(); ++r)
    for (size_t s = 0; s < spec.seeds.size(); ++s) {
      RunInput in;
      in.index = runs.size();
      in.row = r;
      in.seed = spec.seeds[s];
      for (size_t j = 0; j < spec.parameters.size(); ++j)
        in.values.push_back(spec.parameters[j].FromUnit(design[r][j]));
      runs.push_back(in);
    }
  return runs;
}

namespace {
struct Applied {
  ModelParameters params;
  std::vector<EffectRequest> effects;
  bool packing_varies = false;  // porosity or density varied: a packing per run
};

Applied Apply(const CampaignSpec& spec, const ModelParameters& base, const RunInput& in) {
  Applied a{base, {}, false};
  for (size_t j = 0; j < spec.parameters.size(); ++j) {
    const std::string& name = spec.parameters[j].name;
    const double v = in.values[j];
    const size_t dot = name.find('.');
    const std::string section = name.substr(0, dot), key = name.substr(dot + 1);
    if (section == "clay" || section == "geogrid") {
      MicroParameters& m = section == "clay" ? a.params.clay : a.params.geogrid;
      m.*(FindMicroParameter(key)->field) = v;
      if (section == "clay" && (key == "porosity" || key == "density")) a.packing_varies = true;
    } else if (name == "interface.grid_soil_friction") {
      a.params.grid_soil_friction = v;
    } else if (section == "effect") {
      const size_t dot2 = key.find('.');
      a.effects.push_back({key.substr(0, dot2), {{key.substr(dot2 + 1), v}}});
    }
  }
  std::string err;
  if (!a.params.clay.IsValid(&err)) throw std::invalid_argument("[clay] " + err);
  if (!a.params.geogrid.IsValid(&err)) throw std::invalid_argument("[geogrid] " + err);
  return a;
}

double Ishigami(const std::vector<double>& x) {
  return std::sin(x[0]) + 7 * std::sin(x[1]) * std::sin(x[1]) +
         0.1 * std::pow(x[2], 4) * std::sin(x[0]);
}
}  // namespace

RunOutcome RunCampaignRun(const CampaignSpec& spec, const ModelParameters& base, const RunInput& in,
                          const std::string& cache_dir) {
  const auto t0 = std::chrono::steady_clock::now();
  RunOutcome out;
  out.outputs.assign(spec.outputs.size(), NAN);
  try {
    std::vector<std::pair<std::string, double>> named;
    if (spec.test == CampaignTest::kIshigami) {
      if (spec.ishigami_sleep_s > 0)
        std::this_thread::sleep_for(std::chrono::duration<double>(spec.ishigami_sleep_s));
      named = {{"y", Ishigami(in.values)}};
    } else {
      const Applied a = Apply(spec, base, in);
      if (spec.test == CampaignTest::kTensile) {
        TensileOptions o;
        o.grid = GridFor(a.params);
        o.system.threads = spec.threads_per_run;
        const TensileResult r = RunTensileTest(a.params.geogrid, o);
        named = {{"ultimate_tension_kN_per_m", r.ultimate_tension_kn_per_m},
                 {"strain_at_ultimate", r.strain_at_ultimate}};
      } else {
        // The packing comes from the base parameters, so every run of a seed
        // shares it (common random numbers), unless porosity or density vary.
        const MicroParameters& pm = a.packing_varies ? a.params.clay : base.clay;
        CurveRunSpec cs;
        cs.sigma3_kpa = spec.sigma3_kpa;
        cs.strain = spec.strain;
        cs.layers = spec.layers;
        cs.scale = spec.scale;
        cs.seed = in.seed;
        cs.threads = spec.threads_per_run;
        const TriaxialResult r = RunTriaxial(CurveRunFor(a.params, a.effects, pm, cs), cache_dir);
        std::vector<double> e, q;
        size_t ipeak = 0;
        for (size_t k = 0; k < r.curve.size(); ++k) {
          e.push_back(r.curve[k].axial_strain);
          q.push_back(r.curve[k].deviator_stress);
          if (q.back() > q[ipeak]) ipeak = k;
        }
        const CurveMetrics m = ComputeCurveMetrics(e, q);
        named = {{"peak_deviator_kPa", r.peak_deviator / 1e3},
                 {"axial_strain_at_peak", r.axial_strain_at_peak},
                 {"e50_MPa", m.e50 / 1e6},
                 {"volumetric_strain_at_peak", r.curve[ipeak].volumetric_strain},
                 {"peak_grid_tension_kN_per_m", r.peak_grid_tension / 1e3},
                 {"coordination_number", r.curve.back().coordination_number},
                 {"porosity", r.curve.back().porosity},
                 {"max_inertial_number", r.max_inertial_number}};
        const CurvePoint& last = r.curve.back();
        for (size_t k = 0; k < last.sphere_porosity.size(); ++k) {
          named.push_back({fmt::format("sphere{}_porosity", k + 1), last.sphere_porosity[k]});
          named.push_back(
              {fmt::format("sphere{}_coordination_number", k + 1), last.sphere_coordination[k]});
          double mean = 0, var = 0;
          for (const CurvePoint& p : r.curve) mean += p.sphere_porosity[k] / r.curve.size();
          for (const CurvePoint& p : r.curve)
            var += (p.sphere_porosity[k] - mean) * (p.sphere_porosity[k] - mean);
          named.push_back({fmt::format("sphere{}_porosity_sd", k + 1),
                           std::sqrt(var / std::max<size_t>(1, r.curve.size() - 1))});
        }
      }
    }
    for (size_t k = 0; k < spec.outputs.size(); ++k)
      for (const auto& [n, v] : named)
        if (n == spec.outputs[k]) out.outputs[k] = v;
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

}  // namespace demcal
