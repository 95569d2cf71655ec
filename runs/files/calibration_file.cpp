#include "calibration_file.h"

#include <toml++/toml.h>

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "calibrate/model_parameters.h"
#include "runs/files/toml_input.h"

namespace demcal {

namespace {
void CheckKeys(const toml::table& t, const std::vector<std::string>& known,
               const std::string& where) {
  for (const auto& [k, v] : t) {
    if (std::find(known.begin(), known.end(), std::string(k.str())) != known.end()) continue;
    std::string list;
    for (const auto& n : known) list += (list.empty() ? "" : ", ") + n;
    throw std::invalid_argument(where + ": unknown key '" + std::string(k.str()) +
                                "'; known keys: " + list);
  }
}

double Number(const toml::node& n, const std::string& what) {
  if (auto d = n.value<double>()) return *d;
  throw std::invalid_argument(what + " must be a number");
}

std::vector<std::string> Strings(const toml::node& n, const std::string& what) {
  std::vector<std::string> out;
  const toml::array* a = n.as_array();
  if (!a) throw std::invalid_argument(what + " must be a list of strings");
  for (const auto& e : *a) {
    auto s = e.value<std::string>();
    if (!s) throw std::invalid_argument(what + " must be a list of strings");
    out.push_back(*s);
  }
  return out;
}

std::vector<double> Numbers(const toml::node& n, const std::string& what) {
  std::vector<double> out;
  const toml::array* a = n.as_array();
  if (!a) throw std::invalid_argument(what + " must be a list of numbers");
  for (const auto& e : *a) out.push_back(Number(e, what));
  return out;
}
std::vector<uint64_t> Seeds(const toml::node& n, const std::string& what) {
  std::vector<uint64_t> out;
  for (double d : Numbers(n, what)) {
    if (!(d >= 0) || d != std::floor(d))
      throw std::invalid_argument(what + " must list whole, non-negative seeds");
    out.push_back(static_cast<uint64_t>(d));
  }
  return out;
}
}  // namespace

CalibrationConfig ParseCalibrationToml(const std::string& text, const std::string& source) {
  CalibrationConfig c = DefaultCalibrationConfig();
  c.source = source;
  const toml::table t = ParseTomlOrThrow(text, source);
  CheckKeys(t, {"calibration", "parameters", "stages"}, source);
  if (const toml::table* cal = t["calibration"].as_table()) {
    const std::string w = source + ": [calibration]";
    CheckKeys(*cal,
              {"scale",
               "strain",
               "inertial_number",
               "packing_seeds",
               "threads_per_run",
               "noise_probes",
               "robustness_seeds",
               "robustness_sigma3",
               "full_scale",
               "full_scale_layers",
               "full_scale_sigma3",
               "full_scale_loading_ramp",
               "stages",
               "grid_points",
               "drainage",
               "target_scale",
               "target_inertial_number",
               "target_replicate_seed",
               "target_packing_seeds",
               "target_replicate_seeds",
               "volumetric_weight"},
              w);
    for (const auto& [k, v] : *cal) {
      const std::string key(k.str()), what = w + " " + key;
      if (key == "scale") c.scale = Number(v, what);
      if (key == "strain") c.strain = Number(v, what);
      if (key == "inertial_number") c.inertial_number = Number(v, what);
      if (key == "packing_seeds") {
        c.packing_seeds.clear();
        for (double d : Numbers(v, what)) c.packing_seeds.push_back(static_cast<uint64_t>(d));
      }
      if (key == "threads_per_run") c.threads_per_run = static_cast<int>(Number(v, what));
      if (key == "noise_probes") c.noise_probes = static_cast<int>(Number(v, what));
      if (key == "full_scale") c.full_scale = Number(v, what);
      if (key == "target_scale") c.target_scale = Number(v, what);
      if (key == "target_inertial_number") c.target_inertial_number = Number(v, what);
      if (key == "target_replicate_seed")
        c.target_replicate_seed = static_cast<uint64_t>(Number(v, what));
      if (key == "target_packing_seeds") c.target_packing_seeds = Seeds(v, what);
      if (key == "target_replicate_seeds") c.target_replicate_seeds = Seeds(v, what);
      if (key == "full_scale_sigma3") c.full_scale_sigma3_kpa = TomlQuantity(v, "kPa", what);
      if (key == "full_scale_loading_ramp") c.full_scale_loading_ramp = Number(v, what);
      if (key == "grid_points") c.objective.grid_points = static_cast<int>(Number(v, what));
      if (key == "volumetric_weight") c.objective.weights.volumetric = Number(v, what);
      if (key == "drainage") {
        auto d = v.value<std::string>();
        if (!d) throw std::invalid_argument(what + " must be a string");
        c.drainage = *d;
      }
      if (key == "stages") c.stages = Strings(v, what);  // checked below, after [stages]
      if (key == "robustness_seeds") {
        c.robustness_seeds.clear();
        for (double d : Numbers(v, what)) c.robustness_seeds.push_back(static_cast<uint64_t>(d));
      }
      if (key == "robustness_sigma3") c.robustness_sigma3_kpa = Numbers(v, what);
      if (key == "full_scale_layers") {
        c.full_scale_layers.clear();
        for (double d : Numbers(v, what)) c.full_scale_layers.push_back(static_cast<int>(d));
      }
    }
  }
  std::vector<std::string> given;  // parameters the file sets
  if (const toml::table* ps = t["parameters"].as_table()) {
    for (const auto& [k, v] : *ps) {
      const std::string name(k.str()), w = source + ": [parameters.\"" + name + "\"]";
      given.push_back(name);
      CalibrationParameter* p = c.space.Find(name);
      if (!p)
        throw std::invalid_argument(w +
                                    ": unknown parameter; names are clay.NAME, geogrid.NAME "
                                    "(see 'demcal triaxial --help' for NAME) or "
                                    "interface.grid_soil_friction");
      const toml::table* pt = v.as_table();
      if (!pt) throw std::invalid_argument(w + " must be a table (value, lower, upper, scale)");
      CheckKeys(*pt, {"value", "lower", "upper", "scale"}, w);
      for (const auto& [pk, pv] : *pt) {
        const std::string key(pk.str()), what = w + " " + key;
        if (key == "value") p->value = TomlQuantity(pv, p->unit, what);
        if (key == "lower") p->lower = TomlQuantity(pv, p->unit, what);
        if (key == "upper") p->upper = TomlQuantity(pv, p->unit, what);
        if (key == "scale") {
          const auto s = pv.value<std::string>();
          if (!s || (*s != "log" && *s != "linear"))
            throw std::invalid_argument(what + " must be \"log\" or \"linear\"");
          p->log_scale = *s == "log";
        }
      }
    }
  }
  // Other ribs: the aperture must stay a whole multiple of their diameter,
  // and the grid's bond start values follow them (same rib force and
  // stiffness) unless the file sets them.
  if (const CalibrationParameter* rib = c.space.Find(kGridRibRadiusParameter);
      std::find(given.begin(), given.end(), kGridRibRadiusParameter) != given.end()) {
    CheckGridRibRadius(rib->value, source + ": [parameters.\"" + kGridRibRadiusParameter + "\"]");
    const MicroParameters m = DefaultGeogridParameters(rib->value);
    for (const char* key : {"bond_tensile_strength", "bond_cohesion", "bond_effective_modulus"}) {
      const std::string name = std::string("geogrid.") + key;
      if (std::find(given.begin(), given.end(), name) == given.end())
        c.space.Find(name)->value = m.*(FindMicroParameter(key)->field);
    }
  }
  if (const toml::table* ss = t["stages"].as_table()) {
    for (const auto& [k, v] : *ss) {
      const std::string name(k.str()), w = source + ": [stages." + name + "]";
      const toml::table* stt = v.as_table();
      if (!stt) throw std::invalid_argument(w + " must be a table");
      CheckKeys(*stt,
                {"kind",
                 "free",
                 "sigma3",
                 "packing_seeds",
                 "global",
                 "global_evaluations",
                 "population",
                 "local",
                 "local_evaluations",
                 "ceres_iterations",
                 "derivative_step",
                 "function_tolerance",
                 "seed",
                 "target_objective",
                 "max_target_evaluations",
                 "jacobian_step",
                 "initial_radius",
                 "min_radius",
                 "progress_z",
                 "interval_level",
                 "probe_points",
                 "valleys",
                 "valley_separation"},
                w);
      // A new stage starts from the settings of the built-in stage its kind
      // names (tests, optimiser, free list); a built-in stage keeps its kind.
      const auto kind_value = (*stt)["kind"].value<std::string>();
      if ((*stt)["kind"] && !kind_value) throw std::invalid_argument(w + " kind must be a string");
      if (!c.stage.count(name)) {
        if (!kind_value)
          throw std::invalid_argument(w +
                                      " is not a built-in stage; give it kind = \"clay\" (the "
                                      "plain-soil curves) or another of " +
                                      std::string(kStageKinds));
        StageKindFromName(*kind_value);  // throws for an unknown kind
        // Kind names are the names of the built-in stages of that kind.
        StageConfig base = DefaultCalibrationConfig().stage.at(*kind_value);
        base.name = name;
        c.stage[name] = base;
      } else if (kind_value && StageKindFromName(*kind_value) != c.stage[name].kind) {
        throw std::invalid_argument(w + " kind = \"" + *kind_value + "\": '" + name +
                                    "' is a built-in stage of another kind; give the stage a "
                                    "new name to use that kind");
      }
      StageConfig& st = c.stage[name];
      OptimizerOptions& o = st.optimizer;
      for (const auto& [sk, sv] : *stt) {
        const std::string key(sk.str()), what = w + " " + key;
        auto str = [&]() {
          auto s = sv.value<std::string>();
          if (!s) throw std::invalid_argument(what + " must be a string");
          return *s;
        };
        if (key == "free") {
          st.free = Strings(sv, what);
          for (const auto& p : st.free)
            if (!c.space.Find(p))
              throw std::invalid_argument(what + ": unknown parameter '" + p +
                                          "'; names are clay.NAME, geogrid.NAME or "
                                          "interface.grid_soil_friction");
        }
        if (key == "sigma3") st.sigma3_kpa = Numbers(sv, what);
        if (key == "packing_seeds") st.packing_seeds = Seeds(sv, what);
        if (key == "global") o.global = str();
        if (key == "local") o.local = str();
        if (key == "global_evaluations") o.global_evaluations = static_cast<int>(Number(sv, what));
        if (key == "population") o.population = static_cast<int>(Number(sv, what));
        if (key == "local_evaluations") o.local_evaluations = static_cast<int>(Number(sv, what));
        if (key == "ceres_iterations") o.ceres_iterations = static_cast<int>(Number(sv, what));
        if (key == "derivative_step") o.derivative_step = Number(sv, what);
        if (key == "function_tolerance") o.function_tolerance = Number(sv, what);
        if (key == "seed") o.seed = static_cast<uint64_t>(Number(sv, what));
        if (key == "target_objective") o.target_objective = Number(sv, what);
        ScaleBridgeOptions& b = st.bridge;
        const bool bridge_key =
            key == "max_target_evaluations" || key == "jacobian_step" || key == "initial_radius" ||
            key == "min_radius" || key == "progress_z" || key == "interval_level" ||
            key == "probe_points" || key == "valleys" || key == "valley_separation";
        if (bridge_key && st.kind != StageKind::kBridge)
          throw std::invalid_argument(what + " is a setting of a bridge stage (kind = \"bridge\")");
        if (key == "max_target_evaluations")
          b.max_target_evaluations = static_cast<int>(Number(sv, what));
        if (key == "jacobian_step") b.jacobian_step = Number(sv, what);
        if (key == "initial_radius") b.initial_radius = Number(sv, what);
        if (key == "min_radius") b.min_radius = Number(sv, what);
        if (key == "progress_z") b.progress_z = Number(sv, what);
        if (key == "interval_level") b.interval_level = Number(sv, what);
        if (key == "probe_points") b.probe_points = static_cast<int>(Number(sv, what));
        if (key == "valleys") b.valleys = static_cast<int>(Number(sv, what));
        if (key == "valley_separation") b.valley_separation = Number(sv, what);
      }
    }
  }
  for (const auto& s : c.stages) {
    try {
      CheckStageName(c, s);
    } catch (const std::invalid_argument& e) {
      throw std::invalid_argument(source + ": [calibration] stages: " + e.what());
    }
  }
  std::string e;
  if (!c.IsValid(&e)) throw std::invalid_argument(source + ": " + e);
  return c;
}

}  // namespace demcal
