#include "parameter_space.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <sstream>
#include <stdexcept>

#include "kernel/effects/effect.h"
#include "kernel/geogrid.h"
#include "kernel/micro_parameters.h"

namespace demcal {

ParameterSpace::ParameterSpace(std::vector<CalibrationParameter> parameters)
    : parameters_(std::move(parameters)) {}

const CalibrationParameter* ParameterSpace::Find(const std::string& name) const {
  for (const auto& p : parameters_)
    if (p.name == name) return &p;
  return nullptr;
}

CalibrationParameter* ParameterSpace::Find(const std::string& name) {
  for (auto& p : parameters_)
    if (p.name == name) return &p;
  return nullptr;
}

std::vector<std::string> ParameterSpace::FreeNames() const {
  std::vector<std::string> names;
  for (const auto& p : parameters_)
    if (p.free) names.push_back(p.name);
  return names;
}

size_t ParameterSpace::FreeCount() const { return FreeNames().size(); }

std::vector<double> ParameterSpace::ToUnit(const std::vector<double>& v) const {
  std::vector<double> u;
  size_t k = 0;
  for (const auto& p : parameters_) {
    if (!p.free) continue;
    const double x = v.at(k++);
    double t = p.log_scale ? std::log(x / p.lower) / std::log(p.upper / p.lower)
                           : (x - p.lower) / (p.upper - p.lower);
    u.push_back(std::clamp(t, 0.0, 1.0));
  }
  return u;
}

std::vector<double> ParameterSpace::FromUnit(const std::vector<double>& u) const {
  std::vector<double> v;
  size_t k = 0;
  for (const auto& p : parameters_) {
    if (!p.free) continue;
    const double t = std::clamp(u.at(k++), 0.0, 1.0);
    if (p.pinned && t == p.pinned_unit) {
      v.push_back(p.pinned_value);
      continue;
    }
    v.push_back(p.log_scale ? p.lower * std::pow(p.upper / p.lower, t)
                            : p.lower + t * (p.upper - p.lower));
  }
  return v;
}

std::vector<double> ParameterSpace::FreeValues() const {
  std::vector<double> v;
  for (const auto& p : parameters_)
    if (p.free) v.push_back(p.value);
  return v;
}

void ParameterSpace::SetFreeValues(const std::vector<double>& values) {
  size_t k = 0;
  for (auto& p : parameters_)
    if (p.free) p.value = values.at(k++);
}

void ParameterSpace::PinFreeValues() {
  const std::vector<double> u = ToUnit(FreeValues());
  size_t k = 0;
  for (auto& p : parameters_) {
    if (!p.free) continue;
    p.pinned = true;
    p.pinned_unit = u[k++];
    p.pinned_value = p.value;
  }
}

void ParameterSpace::SetFree(const std::vector<std::string>& names) {
  for (const auto& n : names)
    if (!Find(n)) {
      std::string known;
      for (const auto& p : parameters_) known += (known.empty() ? "" : ", ") + p.name;
      throw std::invalid_argument("unknown calibration parameter '" + n +
                                  "'; known parameters: " + known);
    }
  for (auto& p : parameters_) p.free = std::find(names.begin(), names.end(), p.name) != names.end();
}

bool ParameterSpace::IsValid(std::string* error) const {
  for (const auto& p : parameters_) {
    std::ostringstream s;
    if (!(p.lower < p.upper))
      s << "parameter '" << p.name << "': lower bound " << p.lower << " is not below the upper "
        << p.upper << " " << p.unit << "; give lower < upper";
    else if (p.log_scale && !(p.lower > 0))
      s << "parameter '" << p.name << "' is searched on a log scale, so its lower bound must be "
        << "positive (it is " << p.lower << " " << p.unit << ")";
    else if (!(p.value >= p.lower && p.value <= p.upper))
      s << "parameter '" << p.name << "': the start value " << p.value << " " << p.unit
        << " is outside its bounds [" << p.lower << ", " << p.upper
        << "]; move the start value or widen the bounds";
    if (!s.str().empty()) {
      if (error) *error = s.str();
      return false;
    }
  }
  return true;
}

namespace {
struct SearchRange {
  const char* name;
  double lower, upper;
  bool log_scale;
};
// Search ranges of the parameters a stage frees by default: wide enough for
// soft to stiff clays and for the PET grid; admissible ranges (the kernel's
// table) apply to all others.
const SearchRange kSearchRanges[] = {
    {"clay.friction", 0.05, 1.5, false},
    {"clay.effective_modulus", 1e6, 5e8, true},
    {"clay.bond_effective_modulus", 1e4, 5e7, true},
    {"clay.bond_tensile_strength", 2e3, 1e6, true},
    {"clay.bond_cohesion", 2e3, 1e6, true},
    {"geogrid.bond_effective_modulus", 1e8, 1e11, true},
    {"geogrid.bond_tensile_strength", 5e7, 2e9, true},
    {"geogrid.bond_cohesion", 5e7, 2e9, true},
    {"interface.grid_soil_friction", 0.05, 1.5, false},
};
// Plausible ranges narrower than the search range, with the reason.
struct PlausibleRange {
  const char* name;
  double lower, upper;
  const char* why;
};
const PlausibleRange kPlausibleRanges[] = {
    {"clay.friction", 0.05, 1.0,
     "a contact friction coefficient above 1 (45 degrees) is more than mineral surfaces give "
     "(clay minerals 0.1-0.6); a DEM fit reaches it when friction stands in for particle shape "
     "or rolling resistance"},
    {"interface.grid_soil_friction", 0.05, 1.0,
     "a soil-grid friction coefficient above 1 (45 degrees) is more than a PET surface gives; "
     "it stands in for interlocking or adhesion"},
};
}  // namespace

bool LookupParameter(const std::string& name, CalibrationParameter* out) {
  CalibrationParameter p;
  p.name = name;
  const size_t dot = name.find('.');
  if (dot == std::string::npos) return false;
  const std::string section = name.substr(0, dot), key = name.substr(dot + 1);
  if (name == kGridRibRadiusParameter) {
    // Geometry, set rather than fitted: the aperture must stay a whole
    // multiple of the rib particles' diameter, which no continuous search
    // keeps (CalibrationConfig::IsValid refuses to free it).
    p.unit = "m";
    p.value = GeogridOptions{}.particle_radius;
    p.lower = 0.5e-3;
    p.upper = 5e-3;
    p.description = "geogrid: radius of the spheres the ribs are chained from (rib width / 2)";
  } else if (section == "clay" || section == "geogrid") {
    const ParameterInfo* info = FindMicroParameter(key);
    if (!info) return false;
    const MicroParameters m = section == "clay" ? MicroParameters{} : DefaultGeogridParameters();
    p.unit = info->unit;
    p.value = m.*(info->field);
    p.lower = info->lower;
    p.upper = info->upper;
    p.log_scale = info->log_scale;
    p.description = std::string(section == "clay" ? "clay: " : "geogrid: ") + info->description;
  } else if (section == "effect") {
    // effect.NAME.PARAM: an optional physics term, at its neutral value
    // unless a stage frees it.
    const size_t dot2 = key.find('.');
    if (dot2 == std::string::npos) return false;
    const EffectDefinition* e = FindEffect(key.substr(0, dot2));
    if (!e) return false;
    const EffectParameter* ep = nullptr;
    for (const auto& q : e->parameters)
      if (q.name == key.substr(dot2 + 1)) ep = &q;
    if (!ep) return false;
    p.unit = ep->unit;
    p.value = ep->neutral;
    p.lower = ep->lower;
    p.upper = ep->upper;
    p.description = e->name + ": " + ep->description;
  } else if (name == "interface.grid_soil_friction") {
    p.unit = "-";
    p.value = 0.5;  // the geogrid's own friction (Table 5)
    p.lower = 0;
    p.upper = 10;
    p.description = "Coulomb friction coefficient of soil-grid contacts";
  } else {
    return false;
  }
  for (const auto& r : kSearchRanges)
    if (name == r.name) {
      p.lower = r.lower;
      p.upper = r.upper;
      p.log_scale = r.log_scale;
    }
  if (p.log_scale && p.lower <= 0) p.lower = std::max(p.value * 1e-3, 1e-12);
  p.plausible_lower = p.lower;
  p.plausible_upper = p.upper;
  for (const auto& r : kPlausibleRanges)
    if (name == r.name) {
      p.plausible_lower = std::max(p.lower, r.lower);
      p.plausible_upper = std::min(p.upper, r.upper);
      p.plausible_why = r.why;
    }
  *out = p;
  return true;
}

ParameterSpace DefaultParameterSpace() {
  std::vector<CalibrationParameter> ps;
  for (const char* section : {"clay", "geogrid"})
    for (const auto& info : MicroParameterTable()) {
      CalibrationParameter p;
      LookupParameter(std::string(section) + "." + info.name, &p);
      ps.push_back(p);
    }
  CalibrationParameter p;
  LookupParameter(kGridRibRadiusParameter, &p);
  ps.push_back(p);
  LookupParameter("interface.grid_soil_friction", &p);
  ps.push_back(p);
  for (const auto& e : EffectTable())
    for (const auto& q : e.parameters) {
      LookupParameter("effect." + e.name + "." + q.name, &p);
      ps.push_back(p);
    }
  return ParameterSpace(ps);
}

}  // namespace demcal

namespace demcal {

std::vector<CompensationFlag> CompensationFlags(const ParameterSpace& space, double margin) {
  std::vector<CompensationFlag> out;
  const auto names = space.FreeNames();
  const std::vector<double> u = space.ToUnit(space.FreeValues());
  for (size_t k = 0; k < names.size(); ++k) {
    const CalibrationParameter& p = *space.Find(names[k]);
    CompensationFlag f{p.name, p.value, p.lower, p.upper, ""};
    auto g = [](double v) { return fmt::format("{:.3g}", v); };
    const std::string unit = p.unit == "-" ? "" : " " + p.unit;
    if (u[k] <= margin)
      f.reason = "at the lower bound of its search range (" + g(p.lower) + unit + ")";
    else if (u[k] >= 1 - margin)
      f.reason = "at the upper bound of its search range (" + g(p.upper) + unit + ")";
    if (p.plausible_upper > p.plausible_lower &&
        (p.value > p.plausible_upper || p.value < p.plausible_lower)) {
      const bool above = p.value > p.plausible_upper;
      f.reason += std::string(f.reason.empty() ? "" : ", and ") +
                  (above ? "above its plausible " + g(p.plausible_upper)
                         : "below its plausible " + g(p.plausible_lower)) +
                  unit + (p.plausible_why.empty() ? "" : ": " + p.plausible_why);
    }
    if (!f.reason.empty()) out.push_back(f);
  }
  return out;
}

}  // namespace demcal
