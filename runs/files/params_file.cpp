#include "params_file.h"

#include <toml++/toml.h>

#include <fstream>
#include <sstream>
#include <stdexcept>

#include "runs/files/toml_input.h"

namespace demcal {

namespace {
void ReadSection(const toml::table& section, const std::string& name, const std::string& source,
                 MicroParameters* m) {
  for (const auto& [key, node] : section) {
    const std::string k(key.str());
    const ParameterInfo* info = FindMicroParameter(k);
    if (!info) {
      std::string known;
      for (const auto& p : MicroParameterTable()) known += std::string(" ") + p.name;
      throw std::invalid_argument(source + ": unknown key '" + k + "' in [" + name +
                                  "]; known keys:" + known);
    }
    const double v = TomlQuantity(node, info->unit, source + ": [" + name + "] " + k);
    m->*(info->field) = v;
  }
  std::string err;
  if (!m->IsValid(&err)) throw std::invalid_argument(source + ": [" + name + "] " + err);
}
}  // namespace

ModelParameters ParseParamsToml(const std::string& text, const std::string& source) {
  const toml::table tbl = ParseTomlOrThrow(text, source);
  ModelParameters out;
  for (const auto& [key, node] : tbl) {
    const std::string k(key.str());
    if (k == "clay" && node.is_table()) {
      ReadSection(*node.as_table(), k, source, &out.clay);
    } else if (k == "geogrid" && node.is_table()) {
      // rib_radius is the grid's geometry, not a micro-parameter.
      toml::table micro = *node.as_table();
      if (const toml::node* r = micro.get("rib_radius")) {
        out.grid_rib_radius = TomlQuantity(*r, "m", source + ": [geogrid] rib_radius");
        CheckGridRibRadius(out.grid_rib_radius, source + ": [geogrid] rib_radius");
        micro.erase("rib_radius");
        // Values the section does not give follow the rib geometry.
        out.geogrid = DefaultGeogridParameters(out.grid_rib_radius);
      }
      ReadSection(micro, k, source, &out.geogrid);
    } else if (k == "interface" && node.is_table()) {
      for (const auto& [ik, inode] : *node.as_table()) {
        if (ik.str() != "grid_soil_friction")
          throw std::invalid_argument(source + ": unknown key '" + std::string(ik.str()) +
                                      "' in [interface]; known keys: grid_soil_friction");
        const auto v = inode.value<double>();
        if (!v || !(*v >= 0 && *v <= 10))
          throw std::invalid_argument(source +
                                      ": [interface] grid_soil_friction must be a number in "
                                      "[0, 10] (Coulomb coefficient, -)");
        out.grid_soil_friction = *v;
      }
    } else if (k == "effects" && node.is_table()) {
      for (const auto& [ek, enode] : *node.as_table()) {
        const std::string name(ek.str()), where = source + ": [effects." + name + "]";
        if (!enode.is_table())
          throw std::invalid_argument(where + " must be a table of PARAM = VALUE");
        // The table gives each known parameter's unit; unknown effect or
        // parameter names are left to ApplyEffects below, which lists the
        // known ones (the same messages as for --effect).
        const EffectDefinition* def = FindEffect(name);
        EffectRequest r{name, {}};
        for (const auto& [pk, pnode] : *enode.as_table()) {
          const std::string pn(pk.str());
          const EffectParameter* q = nullptr;
          if (def)
            for (const auto& c : def->parameters)
              if (c.name == pn) q = &c;
          r.values[pn] = q ? TomlQuantity(pnode, q->unit, where + " " + pn) : 0.0;
        }
        PhysicsModel check;
        try {
          ApplyEffects({r}, check);
        } catch (const std::invalid_argument& e) {
          throw std::invalid_argument(where + ": " + e.what());
        }
        out.effects.push_back(r);
      }
    } else {
      throw std::invalid_argument(
          source + ": unknown section or key '" + k +
          "'; the sections are [clay], [geogrid], [interface] and [effects.NAME]");
    }
  }
  return out;
}

ModelParameters ReadParamsFile(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw std::invalid_argument("cannot open params file '" + path + "'");
  std::stringstream ss;
  ss << in.rdbuf();
  return ParseParamsToml(ss.str(), path);
}

std::string FormatParamsToml(const ModelParameters& params) {
  std::ostringstream s;
  s.precision(17);
  s << "# demcal micro-parameters, SI units\n[clay]\n";
  auto write = [&](const MicroParameters& m) {
    for (const auto& p : MicroParameterTable())
      if (p.WrittenFor(m)) s << p.name << " = " << m.*(p.field) << "  # " << p.unit << "\n";
  };
  write(params.clay);
  s << "\n[geogrid]\n";
  write(params.geogrid);
  if (params.grid_rib_radius != kDefaultGridRibRadius)
    s << "rib_radius = " << params.grid_rib_radius << "  # m\n";
  s << "\n[interface]\ngrid_soil_friction = " << params.grid_soil_friction << "  # -\n";
  // Only when present, so files (and journal keys) without effects are as
  // before.
  for (const EffectRequest& e : params.effects) {
    s << "\n[effects." << e.name << "]\n";
    const EffectDefinition* def = FindEffect(e.name);
    for (const auto& [k, v] : e.values) {
      std::string unit;
      if (def)
        for (const auto& q : def->parameters)
          if (q.name == k) unit = q.unit;
      s << k << " = " << v << "  # " << unit << "\n";
    }
  }
  return s.str();
}

}  // namespace demcal
