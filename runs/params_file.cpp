#include "params_file.h"

#include <toml++/toml.h>

#include <fstream>
#include <sstream>
#include <stdexcept>

#include "runs/toml_input.h"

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

ParamsFile ParseParamsToml(const std::string& text, const std::string& source) {
  const toml::table tbl = ParseTomlOrThrow(text, source);
  ParamsFile out;
  for (const auto& [key, node] : tbl) {
    const std::string k(key.str());
    if (k == "clay" && node.is_table()) {
      ReadSection(*node.as_table(), k, source, &out.clay);
    } else if (k == "geogrid" && node.is_table()) {
      ReadSection(*node.as_table(), k, source, &out.geogrid);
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
    } else {
      throw std::invalid_argument(source + ": unknown section or key '" + k +
                                  "'; the sections are [clay], [geogrid] and [interface]");
    }
  }
  return out;
}

ParamsFile ReadParamsFile(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw std::invalid_argument("cannot open params file '" + path + "'");
  std::stringstream ss;
  ss << in.rdbuf();
  return ParseParamsToml(ss.str(), path);
}

std::string FormatParamsToml(const ParamsFile& params) {
  std::ostringstream s;
  s.precision(17);
  s << "# demcal micro-parameters, SI units\n[clay]\n";
  for (const auto& p : MicroParameterTable())
    s << p.name << " = " << params.clay.*(p.field) << "  # " << p.unit << "\n";
  s << "\n[geogrid]\n";
  for (const auto& p : MicroParameterTable())
    s << p.name << " = " << params.geogrid.*(p.field) << "  # " << p.unit << "\n";
  s << "\n[interface]\ngrid_soil_friction = " << params.grid_soil_friction << "  # -\n";
  return s.str();
}

}  // namespace demcal
