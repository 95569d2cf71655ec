#include "units.h"

#include <cstdlib>
#include <map>
#include <stdexcept>

namespace demcal {

double ParseQuantity(const std::string& text, const std::string& si_unit) {
  const char* begin = text.c_str();
  char* end = nullptr;
  const double value = std::strtod(begin, &end);
  if (end == begin)
    throw std::invalid_argument("'" + text + "' is not a number with an optional unit");
  std::string unit(end);
  unit.erase(0, unit.find_first_not_of(" \t"));
  unit.erase(unit.find_last_not_of(" \t") + 1);
  if (unit.empty() || unit == si_unit) return value;
  // Factor to SI, grouped by the SI unit they convert to.
  static const std::map<std::string, std::map<std::string, double>> factors = {
      {"Pa", {{"kPa", 1e3}, {"MPa", 1e6}, {"GPa", 1e9}, {"N/m^2", 1}, {"N/m2", 1}}},
      {"kg/m^3", {{"g/cm^3", 1e3}, {"kg/m3", 1}, {"g/cm3", 1e3}}},
      {"m", {{"mm", 1e-3}, {"cm", 1e-2}, {"um", 1e-6}}},
      {"deg", {{"rad", 57.29577951308232}}},
      {"1/s", {{"%/s", 1e-2}, {"1/min", 1.0 / 60}}},
      {"-", {{"%", 1e-2}}},
  };
  const auto group = factors.find(si_unit);
  if (group != factors.end()) {
    const auto f = group->second.find(unit);
    if (f != group->second.end()) return value * f->second;
  }
  std::string known = si_unit;
  if (group != factors.end())
    for (const auto& [u, f] : group->second) known += ", " + u;
  throw std::invalid_argument("unit '" + unit + "' in '" + text + "' is not a unit of " + si_unit +
                              " (accepted: " + known + ")");
}

}  // namespace demcal
