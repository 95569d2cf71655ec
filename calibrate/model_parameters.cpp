#include "model_parameters.h"

#include <stdexcept>

namespace demcal {

void CheckGridRibRadius(double rib_radius, const std::string& where) {
  GeogridOptions g;
  g.particle_radius = rib_radius;
  std::string err;
  if (!g.IsValid(&err))
    throw std::invalid_argument(where + ": " + err + " (20 mm apertures: 1, 1.25, 2, 2.5 mm ...)");
}

ModelParameters ParamsFromSpace(const ParameterSpace& space) {
  ModelParameters p;
  for (const auto& c : space.parameters()) {
    const size_t dot = c.name.find('.');
    const std::string section = c.name.substr(0, dot), key = c.name.substr(dot + 1);
    if (c.name == kGridRibRadiusParameter) {
      p.grid_rib_radius = c.value;
    } else if (section == "clay" || section == "geogrid") {
      MicroParameters& m = section == "clay" ? p.clay : p.geogrid;
      m.*(FindMicroParameter(key)->field) = c.value;
    } else if (c.name == "interface.grid_soil_friction") {
      p.grid_soil_friction = c.value;
    }
  }
  return p;
}

std::vector<EffectRequest> EffectsFromSpace(const ParameterSpace& space) {
  std::vector<EffectRequest> out;
  for (const auto& e : EffectTable()) {
    EffectRequest r{e.name, {}};
    bool on = false;
    for (const auto& q : e.parameters) {
      const CalibrationParameter* c = space.Find("effect." + e.name + "." + q.name);
      if (c && c->value != q.neutral) on = true;
      if (c) r.values[q.name] = c->value;
    }
    if (on) out.push_back(r);
  }
  return out;
}

void SpaceFromParams(const ModelParameters& params, ParameterSpace* space) {
  for (auto& c : space->mutable_parameters()) {
    const size_t dot = c.name.find('.');
    const std::string section = c.name.substr(0, dot), key = c.name.substr(dot + 1);
    if (c.name == kGridRibRadiusParameter) {
      c.value = params.grid_rib_radius;
    } else if (section == "clay" || section == "geogrid") {
      const MicroParameters& m = section == "clay" ? params.clay : params.geogrid;
      c.value = m.*(FindMicroParameter(key)->field);
    } else if (c.name == "interface.grid_soil_friction") {
      c.value = params.grid_soil_friction;
    }
  }
  for (const EffectRequest& e : params.effects)
    for (const auto& [k, v] : e.values)
      if (CalibrationParameter* c = space->Find("effect." + e.name + "." + k)) c->value = v;
}

}  // namespace demcal
