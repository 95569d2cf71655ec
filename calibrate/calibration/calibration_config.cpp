#include "calibration_config.h"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <stdexcept>

#include "calibrate/model_parameters.h"
#include "kernel/geogrid.h"
#include "kernel/micro_parameters.h"

namespace demcal {

namespace {
std::string Number(double v) {
  std::ostringstream s;
  s << v;
  return s.str();
}
}  // namespace

StageKind StageKindFromName(const std::string& n) {
  if (n == "geogrid") return StageKind::kGeogrid;
  if (n == "clay") return StageKind::kClay;
  if (n == "interface") return StageKind::kInterface;
  if (n == "validation") return StageKind::kValidation;
  if (n == "fullscale") return StageKind::kFullScale;
  if (n == "bridge") return StageKind::kBridge;
  throw std::invalid_argument("unknown stage kind '" + n + "'; kinds are " + kStageKinds);
}

void CheckStageName(const CalibrationConfig& c, const std::string& name) {
  if (c.stage.count(name)) return;
  std::string known;
  for (const auto& [n, st] : c.stage) known += (known.empty() ? "" : ", ") + n;
  throw std::invalid_argument("unknown calibration stage '" + name + "'; stages are " + known +
                              ", or define [stages." + name + "] with kind = one of " +
                              kStageKinds + " in the config");
}

CalibrationConfig DefaultCalibrationConfig() {
  CalibrationConfig c;
  StageConfig g{"geogrid",
                StageKind::kGeogrid,
                {"geogrid.bond_effective_modulus", "geogrid.bond_tensile_strength"},
                {},
                {},
                {},
                {}};
  // The strip's response is nearly linear in both (tension ~ sigma-bar_c,
  // elongation ~ sigma-bar_c / E-bar*) and the start comes from the beam
  // formula, so LM alone is enough; the lattice has no packing noise.
  g.optimizer.global = "none";
  g.optimizer.ceres_iterations = 4;
  g.optimizer.derivative_step = 0.02;
  // Inside 1% of both targets (the tolerance is 2% and 8%).
  g.optimizer.target_objective = 2e-4;
  StageConfig k{"clay",
                StageKind::kClay,
                {"clay.friction", "clay.effective_modulus", "clay.bond_effective_modulus",
                 "clay.bond_tensile_strength", "clay.bond_cohesion"},
                {},
                {},
                {},
                {}};
  k.optimizer.global = "crs2";
  k.optimizer.global_evaluations = 12;
  // Rejected LM steps cost one evaluation (BatchCost reuses the Jacobian).
  // One iteration: on the seed data six found nothing below the CRS2 best
  // (the steps are lost in the chaos noise) and cost ~250 s; the cohesion
  // stage refines friction anyway.
  k.optimizer.ceres_iterations = 1;
  // Under common random numbers the objective still jumps by ~30% between
  // points 1e-9 apart (measured by the noise probe): only steps of ~10% of
  // a range move it by more than that.
  k.optimizer.derivative_step = 0.1;
  // Moist clay's cohesion: capillary suction survives bond breakage, so the
  // plain curves harden to 15% strain as the lab's do (bond cohesion alone
  // softens after the peak). It trades off against friction (intercept and
  // slope of the strength envelope), so both are searched together, on a
  // grid (DIRECT) because single points are noisy; the other clay values
  // stay at the clay stage's result. Measured on the seed data: validation
  // objective 0.47 against 0.83 without it (docs/studies/calibration_seed.md).
  StageConfig h{
      "cohesion", StageKind::kClay, {"clay.friction", std::string(kSuctionParameter)}, {}, {}, {},
      {}};
  // DIRECT alone: on the seed data its 10 points found the best at the
  // 9th; an LM iteration after it (7 evaluations, ~110 s) moved the
  // objective from 0.043 to 0.034, inside the noise probes' s.d. of 0.027.
  h.optimizer.global = "direct";
  h.optimizer.global_evaluations = 10;
  h.optimizer.local = "none";
  h.optimizer.derivative_step = 0.1;
  // One weak parameter, and a reinforced run costs ~17 core-s at scale 3:
  // fitted on the 100 kPa tests, checked on all in the validation stage.
  // DIRECT alone: a 1-D grid of 6 points resolves it to ~0.05; an LM polish
  // after it moved the objective by less than its noise.
  StageConfig i{"interface", StageKind::kInterface, {"interface.grid_soil_friction"}, {100}, {}, {},
                {}};
  i.optimizer.global = "direct";
  i.optimizer.global_evaluations = 6;
  i.optimizer.local = "none";
  i.optimizer.derivative_step = 0.1;
  StageConfig v{"validation", StageKind::kValidation, {}, {}, {}, {}, {}};
  v.optimizer.global = "none";
  v.optimizer.local = "none";
  StageConfig f{"fullscale", StageKind::kFullScale, {}, {}, {}, {}, {}};
  f.optimizer = v.optimizer;
  // The bridge: 12 tests per target evaluation, five evaluations = 60
  // target-scale runs (the start on two packings and three steps).
  StageConfig b{"bridge", StageKind::kBridge, {}, {}, {}, {}, {}};
  b.optimizer = v.optimizer;
  for (const StageConfig& s : {g, k, h, i, v, f, b}) c.stage[s.name] = s;
  // Suction starts at its neutral 0 (the clay stage runs without it) and is
  // searched up to 100 kPa, a moist clay's matric suction.
  CalibrationParameter* suction = c.space.Find(kSuctionParameter);
  suction->lower = 0;
  suction->upper = kSuctionUpper;
  suction->log_scale = false;
  return c;
}

namespace {
// True when the calibration's tests are undrained (config or recordings).
bool UndrainedTests(const CalibrationConfig& config, const LabData& lab) {
  if (config.drainage != "from_lab") return config.drainage == "undrained";
  const auto it = lab.metadata.find("drainage");
  return it != lab.metadata.end() && it->second == "undrained";
}
}  // namespace

CalibrationConfig ResolveDrainage(const CalibrationConfig& config, const LabData& lab) {
  CalibrationConfig c = config;
  if (!UndrainedTests(c, lab)) return c;
  CalibrationParameter* p = c.space.Find(kPoreFluidParameter);
  CalibrationParameter neutral;
  LookupParameter(kPoreFluidParameter, &neutral);
  if (p->lower == neutral.lower && p->upper == neutral.upper && !p->log_scale) {
    p->lower = kPoreFluidLower;
    p->upper = kPoreFluidUpper;
    p->log_scale = true;
  }
  if (p->value == neutral.value) p->value = kPoreFluidStart;
  auto stage = c.stage.find("clay");
  if (stage != c.stage.end()) {
    std::vector<std::string>& free = stage->second.free;
    if (std::find(free.begin(), free.end(), kPoreFluidParameter) == free.end())
      free.push_back(kPoreFluidParameter);
  }
  return c;
}

std::vector<uint64_t> CalibrationConfig::TargetPathSeeds() const {
  if (!target_packing_seeds.empty()) return target_packing_seeds;
  return {packing_seeds.empty() ? uint64_t{1} : packing_seeds[0]};
}
std::vector<uint64_t> CalibrationConfig::TargetReplicateSeeds() const {
  if (!target_replicate_seeds.empty()) return target_replicate_seeds;
  return {target_replicate_seed};
}

bool CalibrationConfig::IsValid(std::string* error) const {
  auto fail = [&](const std::string& m) {
    if (error) *error = m;
    return false;
  };
  if (drainage != "from_lab" && drainage != "drained" && drainage != "undrained")
    return fail("drainage = \"" + drainage +
                "\" is not known; use \"from_lab\" (the recordings' '# drainage:' line), "
                "\"drained\" or \"undrained\"");
  if (!(scale >= 1 && scale <= 6))
    return fail("scale must be in [1, 6] (1 = the study's 26,000 particles, 3 = ~1,000)");
  if (!(full_scale >= 1 && full_scale <= 6)) return fail("full_scale must be in [1, 6]");
  if (!(strain > 0 && strain <= 0.3)) return fail("strain must be in (0, 0.3] (a fraction)");
  if (!(full_scale_loading_ramp >= 0 && full_scale_loading_ramp < 0.5 * strain))
    return fail("full_scale_loading_ramp must be in [0, half of strain); a fraction, 0.002 = 0.2%");
  if (!(target_scale >= 1 && target_scale <= 6)) return fail("target_scale must be in [1, 6]");
  if (!(target_inertial_number >= 0 && target_inertial_number <= 1e-2))
    return fail("target_inertial_number must be in [0, 0.01] (0 = inertial_number)");
  if (!(inertial_number > 0 && inertial_number <= 1e-2))
    return fail("inertial_number must be in (0, 0.01]; quasi-static tests need < 1e-3");
  if (threads_per_run < 1) return fail("threads_per_run must be at least 1");
  if (!(objective.weights.volumetric >= 0 && objective.weights.volumetric <= 100))
    return fail(
        "volumetric_weight must be in [0, 100] (1 = a recorded volume change counts as "
        "much as q; 0 = q alone, as --hold-out volumetric)");
  if (packing_seeds.empty()) return fail("packing_seeds must list at least one seed");
  std::string e;
  if (!space.IsValid(&e)) return fail(e);
  for (const auto& name : stages) {
    if (!stage.count(name)) return fail("stage '" + name + "' has no settings");
    const StageConfig& s = stage.at(name);
    for (const auto& p : s.free) {
      if (!space.Find(p)) return fail("stage " + name + " frees the unknown parameter '" + p + "'");
      if (p == kGridRibRadiusParameter)
        return fail("stage " + name + " frees " + p +
                    ", which is geometry (the aperture must stay a whole multiple of the rib "
                    "particles' diameter): set it under [parameters.\"" +
                    p + "\"] instead");
    }
    if (!s.optimizer.IsValid(&e)) return fail("stage " + name + ": " + e);
    if (s.kind == StageKind::kBridge) {
      if (!s.bridge.IsValid(&e)) return fail("stage " + name + ": " + e);
      if (!(target_scale < scale))
        return fail("stage " + name + " bridges to target_scale " + Number(target_scale) +
                    ", which is not finer than the calibration's scale " + Number(scale) +
                    ": the target must have more particles (a smaller scale, 1 = the study's "
                    "specimen); set --target-scale below --scale");
      if (target_packing_seeds.empty() != target_replicate_seeds.empty() ||
          target_packing_seeds.size() != target_replicate_seeds.size() ||
          target_packing_seeds.size() > 8)
        return fail(
            "target_packing_seeds and target_replicate_seeds must list the same number of seeds "
            "(1 to 8: each target evaluation the mean of that many packings), or neither be set");
      for (uint64_t a : TargetPathSeeds())
        for (uint64_t b : TargetReplicateSeeds())
          if (a == b)
            return fail(target_packing_seeds.empty()
                            ? std::string("target_replicate_seed must differ from packing_seeds[0] "
                                          "(the replicate measures the noise between two "
                                          "packings)")
                            : "seed " + std::to_string(a) +
                                  " is in both target_packing_seeds and target_replicate_seeds "
                                  "(the replicates measure the noise between packings)");
    }
    if (!s.packing_seeds.empty() &&
        (s.kind == StageKind::kGeogrid || s.kind == StageKind::kValidation ||
         s.kind == StageKind::kFullScale))
      return fail("stage " + name +
                  " sets packing_seeds, but only clay and interface stages average packings "
                  "(the validation uses [calibration] packing_seeds and robustness_seeds)");
  }
  return true;
}

namespace {
// "clay.X" or "geogrid.X" for a micro-parameter added after journals
// existed (ParameterInfo::only_when_set).
bool OnlyWhenSetMicroParameter(const std::string& name) {
  const size_t dot = name.find('.');
  if (dot == std::string::npos) return false;
  const std::string section = name.substr(0, dot);
  if (section != "clay" && section != "geogrid") return false;
  const ParameterInfo* info = FindMicroParameter(name.substr(dot + 1));
  return info && info->only_when_set;
}
}  // namespace

std::string CalibrationConfig::Describe(bool with_budgets) const {
  std::ostringstream s;
  s.precision(17);
  s << "scale=" << scale << "\nstrain=" << strain << "\ninertial_number=" << inertial_number
    << "\nthreads_per_run=" << threads_per_run << "\npacking_seeds=";
  for (auto v : packing_seeds) s << v << ";";
  s << "\ngrid_points=" << objective.grid_points << "\nweights=" << objective.weights.curve << ","
    << objective.weights.peak << "," << objective.weights.e50 << "," << objective.weights.tension
    << "," << objective.weights.elongation << "\n";
  // Only when set: the default's journals were written before the weight
  // existed, and it changes no run (only the objective's path).
  if (objective.weights.volumetric != 1.0)
    s << "volumetric_weight=" << objective.weights.volumetric << "\n";
  s << "noise_probes=" << noise_probes << "\nrobustness:";
  for (auto v : robustness_seeds) s << v << ";";
  for (auto v : robustness_sigma3_kpa) s << v << ";";
  s << "\ndrainage=" << drainage;
  s << "\nfull_scale=" << full_scale << "," << full_scale_sigma3_kpa << ":";
  for (auto v : full_scale_layers) s << v << ";";
  s << "\n";
  std::vector<std::string> freed;
  for (const auto& [name, st] : stage) freed.insert(freed.end(), st.free.begin(), st.free.end());
  for (const auto& p : space.parameters()) {
    // An effect at its neutral value and freed by no stage changes no run
    // (bit-identity), so it stays out: adding effects to the table must not
    // invalidate existing journals.
    CalibrationParameter neutral;
    if ((p.name.rfind("effect.", 0) == 0 || p.name == kGridRibRadiusParameter ||
         OnlyWhenSetMicroParameter(p.name)) &&
        LookupParameter(p.name, &neutral) && p.value == neutral.value && p.lower == neutral.lower &&
        p.upper == neutral.upper && std::find(freed.begin(), freed.end(), p.name) == freed.end())
      continue;
    s << p.name << "=" << p.value << "[" << p.lower << "," << p.upper << "]"
      << (p.log_scale ? "log" : "lin") << "\n";
  }
  // The bridge's settings only when they are not the built-in ones, so the
  // journals of calibrations made before the bridge existed stay valid (its
  // runs are keyed by their own scale anyway).
  const CalibrationConfig defaults = DefaultCalibrationConfig();
  const ScaleBridgeOptions bd;
  if (target_scale != defaults.target_scale || target_inertial_number != 0 ||
      target_replicate_seed != defaults.target_replicate_seed)
    s << "target=" << target_scale << "," << target_inertial_number << "," << target_replicate_seed
      << "\n";
  // Only when set, so journals made before them stay valid.
  if (!target_packing_seeds.empty()) {
    s << "target_packings=";
    for (auto v : target_packing_seeds) s << v << ";";
    s << "/";
    for (auto v : target_replicate_seeds) s << v << ";";
    s << "\n";
  }
  for (const auto& [name, st] : stage) {
    const OptimizerOptions& o = st.optimizer;
    if (st.kind == StageKind::kBridge) {
      const ScaleBridgeOptions& b = st.bridge;
      if (st.free.empty() && st.sigma3_kpa.empty() &&
          (!with_budgets || b.max_target_evaluations == bd.max_target_evaluations) &&
          b.jacobian_step == bd.jacobian_step && b.initial_radius == bd.initial_radius &&
          b.min_radius == bd.min_radius && b.progress_z == bd.progress_z &&
          b.broyden_updates == bd.broyden_updates && b.interval_level == bd.interval_level &&
          b.undetermined_fraction == bd.undetermined_fraction &&
          b.probe_points == bd.probe_points && b.valleys == bd.valleys &&
          b.valley_separation == bd.valley_separation)
        continue;
      s << "bridge " << name << ":"
        << (with_budgets ? std::to_string(b.max_target_evaluations) : std::string("*")) << ","
        << b.jacobian_step << "," << b.initial_radius << "," << b.min_radius << "," << b.progress_z
        << "," << b.broyden_updates << "," << b.interval_level << "," << b.undetermined_fraction
        << ";";
      // Only when set, so journals made before the valley probe stay valid.
      if (b.probe_points != bd.probe_points) s << "probe=" << b.probe_points << ";";
      if (b.valleys != bd.valleys || b.valley_separation != bd.valley_separation)
        s << "valleys=" << b.valleys << "," << b.valley_separation << ";";
    }
    s << "stage " << name << ":";
    for (const auto& f : st.free) s << f << ";";
    for (double v : st.sigma3_kpa) s << v << "kPa;";
    // Only when set, so journals of configurations without it stay valid.
    if (!st.packing_seeds.empty()) {
      s << "packings=";
      for (auto v : st.packing_seeds) s << v << ";";
    }
    s << o.global << "," << o.global_evaluations << "," << o.population << "," << o.local << ","
      << o.local_evaluations << "," << o.ceres_iterations << "," << o.derivative_step << ","
      << o.function_tolerance << "," << o.seed << "," << o.target_objective << "\n";
  }
  return s.str();
}

}  // namespace demcal
