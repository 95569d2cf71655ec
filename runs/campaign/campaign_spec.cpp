#include "campaign_spec.h"

#include <toml++/toml.h>

#include <set>
#include <sstream>
#include <stdexcept>

#include "kernel/effects/effect.h"
#include "kernel/micro_parameters.h"
#include "runs/campaign/sensitivity.h"
#include "runs/files/toml_input.h"

namespace demcal {

const std::vector<std::string>& KnownOutputs(CampaignTest test) {
  static const std::vector<std::string> tri = {
      "peak_deviator_kPa", "axial_strain_at_peak", "e50_MPa", "volumetric_strain_at_peak",
      "peak_grid_tension_kN_per_m", "coordination_number", "porosity", "max_inertial_number",
      // Measuring spheres 1-4 (top to bottom) at the end of loading, and the
      // standard deviation of their porosity over the loading.
      "sphere1_porosity", "sphere2_porosity", "sphere3_porosity", "sphere4_porosity",
      "sphere1_coordination_number", "sphere2_coordination_number", "sphere3_coordination_number",
      "sphere4_coordination_number", "sphere1_porosity_sd", "sphere2_porosity_sd",
      "sphere3_porosity_sd", "sphere4_porosity_sd"};
  static const std::vector<std::string> ten = {"ultimate_tension_kN_per_m", "strain_at_ultimate"};
  static const std::vector<std::string> ish = {"y"};
  return test == CampaignTest::kTriaxial ? tri : test == CampaignTest::kTensile ? ten : ish;
}

namespace {
[[noreturn]] void Fail(const std::string& source, const std::string& what) {
  throw std::invalid_argument(source + ": " + what);
}

// The SI unit of a varied parameter's values.
std::string UnitOf(const std::string& name, const std::string& source) {
  const size_t dot = name.find('.');
  const std::string section = name.substr(0, dot),
                    key = dot == std::string::npos ? "" : name.substr(dot + 1);
  if (section == "clay" || section == "geogrid") {
    const ParameterInfo* p = FindMicroParameter(key);
    if (!p) Fail(source, "unknown parameter '" + name + "' (see the [clay] keys in the README)");
    return p->unit;
  }
  if (name == "interface.grid_soil_friction") return "-";
  if (section == "effect") {
    const size_t dot2 = key.find('.');
    const EffectDefinition* e = FindEffect(key.substr(0, dot2));
    if (e && dot2 != std::string::npos)
      for (const auto& p : e->parameters)
        if (p.name == key.substr(dot2 + 1)) return p.unit;
    Fail(source, "unknown effect parameter '" + name + "' (see 'demcal effects')");
  }
  if (name.size() == 2 && name[0] == 'x' && name[1] >= '1' && name[1] <= '9') return "-";
  Fail(source, "unknown parameter '" + name +
                   "'; use clay.NAME, geogrid.NAME, interface.grid_soil_friction or "
                   "effect.EFFECT.PARAM");
}

double Quantity(const toml::node* n, const std::string& unit, const std::string& what,
                const std::string& source) {
  if (!n) Fail(source, what + " is missing");
  return TomlQuantity(*n, unit, source + ": " + what);
}

void CheckKeys(const toml::table& t, const std::set<std::string>& known, const std::string& where,
               const std::string& source) {
  for (const auto& [k, v] : t)
    if (!known.count(std::string(k.str()))) {
      std::string list;
      for (const auto& s : known) list += " " + s;
      Fail(source, "unknown key '" + std::string(k.str()) + "' in [" + where + "]; known:" + list);
    }
}
}  // namespace

UnitDesign CampaignSpec::Design() const {
  const int d = static_cast<int>(parameters.size());
  if (method == "factorial") return FullFactorial(std::vector<int>(d, levels));
  if (method == "lhs") return LatinHypercube(runs, d, design_seed);
  if (method == "sobol") return SobolSequence(runs, d);
  if (method == "morris") return MakeMorrisDesign(d, trajectories, design_seed, levels).points;
  if (method == "saltelli") return MakeSaltelliDesign(d, base).points;
  throw std::invalid_argument("unknown design method '" + method + "'");
}

CampaignSpec ParseCampaignToml(const std::string& text, const std::string& source) {
  const toml::table t = ParseTomlOrThrow(text, source);
  CampaignSpec c;
  c.source = source;
  c.text = text;
  CheckKeys(t, {"campaign", "test", "design", "parameter", "outputs", "replicates", "run"}, "top",
            source);
  if (auto* s = t["campaign"].as_table()) {
    CheckKeys(*s, {"name"}, "campaign", source);
    c.name = (*s)["name"].value_or(c.name);
  }
  const toml::table* test = t["test"].as_table();
  if (!test) Fail(source, "a campaign needs a [test] section");
  CheckKeys(*test, {"kind", "sigma3_kPa", "layers", "scale", "strain", "sleep_s"}, "test", source);
  const std::string kind = (*test)["kind"].value_or(std::string("triaxial"));
  if (kind == "triaxial")
    c.test = CampaignTest::kTriaxial;
  else if (kind == "tensile")
    c.test = CampaignTest::kTensile;
  else if (kind == "ishigami")
    c.test = CampaignTest::kIshigami;
  else
    Fail(source, "[test] kind = '" + kind + "': use triaxial, tensile or ishigami");
  if (test->contains("sigma3_kPa"))
    c.sigma3_kpa = Quantity((*test).get("sigma3_kPa"), "-", "[test] sigma3_kPa", source);
  c.layers = (*test)["layers"].value_or(0);
  c.scale = (*test)["scale"].value_or(c.scale);
  c.strain = (*test)["strain"].value_or(c.strain);
  c.ishigami_sleep_s = (*test)["sleep_s"].value_or(0.0);
  if (!(c.sigma3_kpa > 0)) Fail(source, "[test] sigma3_kPa must be positive");
  if (c.layers < 0 || c.layers > 10) Fail(source, "[test] layers must be 0..10");
  if (!(c.scale > 0)) Fail(source, "[test] scale must be positive");
  if (!(c.strain > 0 && c.strain < 0.6)) Fail(source, "[test] strain is a fraction in (0, 0.6)");

  if (auto* d = t["design"].as_table()) {
    CheckKeys(*d, {"method", "runs", "levels", "trajectories", "base", "seed"}, "design", source);
    c.method = (*d)["method"].value_or(c.method);
    c.runs = (*d)["runs"].value_or(c.runs);
    c.levels = (*d)["levels"].value_or(c.levels);
    c.trajectories = (*d)["trajectories"].value_or(c.trajectories);
    c.base = (*d)["base"].value_or(c.base);
    c.design_seed = (*d)["seed"].value_or(int64_t{1});
  }
  const std::set<std::string> methods = {"factorial", "lhs", "sobol", "morris", "saltelli"};
  if (!methods.count(c.method))
    Fail(source,
         "[design] method = '" + c.method + "': use factorial, lhs, sobol, morris or saltelli");
  if (c.runs < 1 || c.levels < 1 || c.trajectories < 2 || c.base < 2)
    Fail(source, "[design] runs, levels must be >= 1; trajectories, base >= 2");

  const toml::array* params = t["parameter"].as_array();
  if (!params || params->empty()) Fail(source, "a campaign needs at least one [[parameter]]");
  std::set<std::string> names;
  for (const auto& node : *params) {
    const toml::table* p = node.as_table();
    if (!p) Fail(source, "[[parameter]] entries must be tables");
    CheckKeys(*p, {"name", "distribution", "lower", "upper", "mean", "sd"}, "parameter", source);
    ParameterRange r;
    r.name = (*p)["name"].value_or(std::string());
    if (r.name.empty()) Fail(source, "every [[parameter]] needs a name");
    if (!names.insert(r.name).second) Fail(source, "parameter '" + r.name + "' is varied twice");
    const std::string unit = UnitOf(r.name, source);
    try {
      r.distribution = ParseDistribution((*p)["distribution"].value_or(std::string("uniform")));
    } catch (const std::invalid_argument& e) {
      Fail(source, r.name + ": " + e.what());
    }
    if (r.distribution == Distribution::kNormal) {
      r.a = Quantity(p->get("mean"), unit, r.name + " mean", source);
      r.b = Quantity(p->get("sd"), unit, r.name + " sd", source);
    } else {
      r.a = Quantity(p->get("lower"), unit, r.name + " lower", source);
      r.b = Quantity(p->get("upper"), unit, r.name + " upper", source);
    }
    std::string err;
    if (!r.IsValid(&err)) Fail(source, err);
    c.parameters.push_back(r);
  }
  if (c.test == CampaignTest::kIshigami && c.parameters.size() != 3)
    Fail(source, "the ishigami test takes exactly three parameters x1, x2, x3");
  if (c.method == "sobol" && c.parameters.size() > 40)
    Fail(source, "Sobol' designs take at most 40 parameters");

  if (auto* o = t["outputs"].as_table()) {
    CheckKeys(*o, {"list"}, "outputs", source);
    if (auto* l = (*o)["list"].as_array())
      for (const auto& v : *l) c.outputs.push_back(v.value_or(std::string()));
  }
  if (c.outputs.empty()) c.outputs = {KnownOutputs(c.test).front()};
  for (const auto& o : c.outputs) {
    bool ok = false;
    for (const auto& k : KnownOutputs(c.test)) ok = ok || k == o;
    if (!ok) {
      std::string list;
      for (const auto& k : KnownOutputs(c.test)) list += " " + k;
      Fail(source, "unknown output '" + o + "'; this test reports:" + list);
    }
  }
  if (auto* r = t["replicates"].as_table()) {
    CheckKeys(*r, {"seeds"}, "replicates", source);
    if (auto* s = (*r)["seeds"].as_array()) {
      c.seeds.clear();
      for (const auto& v : *s) c.seeds.push_back(static_cast<uint64_t>(v.value_or(int64_t{1})));
    }
    if (c.seeds.empty()) Fail(source, "[replicates] seeds must list at least one seed");
  }
  if (auto* r = t["run"].as_table()) {
    CheckKeys(*r, {"threads", "params"}, "run", source);
    c.threads_per_run = (*r)["threads"].value_or(1);
    c.base_params = (*r)["params"].value_or(std::string());
    if (c.threads_per_run < 1) Fail(source, "[run] threads must be at least 1");
  }
  return c;
}

}  // namespace demcal
