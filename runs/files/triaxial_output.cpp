#include "triaxial_output.h"

#include <fmt/format.h>

#include <algorithm>
#include <cstdio>
#include <stdexcept>
#include <type_traits>
#include <unordered_map>

#include "gnuplot_figure.h"
#include "h5_file.h"
#include "objectives/curve_metrics.h"

namespace demcal {

void WriteCurveCsv(const std::string& path, const TriaxialResult& r) {
  std::FILE* f = std::fopen(path.c_str(), "w");
  if (!f) throw std::runtime_error("cannot write " + path);
  fmt::print(f,
             "axial_strain,deviator_stress_kPa,volumetric_strain,confining_stress_kPa,"
             "coordination_number,intact_bonds,broken_bonds,axial_stress_kPa,porosity,"
             "inertial_number,time_s,step,grid_max_tension_kN_per_m,grid_mean_tension_kN_per_m,"
             "sigma3_kPa,layers\n");
  for (const CurvePoint& p : r.curve)
    fmt::print(f,
               "{:.8g},{:.8g},{:.8g},{:.8g},{:.6g},{},{},{:.8g},{:.6g},{:.4g},{:.8g},{},{:.6g},"
               "{:.6g},{:g},{}\n",
               p.axial_strain, p.deviator_stress / 1e3, p.volumetric_strain,
               p.confining_stress / 1e3, p.coordination_number, p.intact_bonds, p.broken_bonds,
               p.axial_stress / 1e3, p.porosity, p.inertial_number, p.time, p.step,
               p.grid_max_tension / 1e3, p.grid_mean_tension / 1e3, r.sigma3 / 1e3, r.layers);
  std::fclose(f);
}

void WriteSpheresCsv(const std::string& path, const TriaxialResult& r) {
  std::FILE* f = std::fopen(path.c_str(), "w");
  if (!f) throw std::runtime_error("cannot write " + path);
  const size_t n = r.curve.empty() ? 0 : r.curve[0].sphere_porosity.size();
  fmt::print(f, "axial_strain");
  for (size_t k = 1; k <= n; ++k)
    fmt::print(f, ",sphere{0}_porosity,sphere{0}_coordination_number,sphere{0}_particles", k);
  fmt::print(f, "\n");
  for (const CurvePoint& p : r.curve) {
    fmt::print(f, "{:.8g}", p.axial_strain);
    for (size_t k = 0; k < n; ++k)
      fmt::print(f, ",{:.6g},{:.6g},{}", p.sphere_porosity[k], p.sphere_coordination[k],
                 p.sphere_particles[k]);
    fmt::print(f, "\n");
  }
  std::fclose(f);
}

nlohmann::json SummaryJson(const TriaxialResult& r) {
  std::vector<double> e, q;
  for (const CurvePoint& p : r.curve) {
    e.push_back(p.axial_strain);
    q.push_back(p.deviator_stress);
  }
  const CurveMetrics m = ComputeCurveMetrics(e, q);
  nlohmann::json j;
  j["peak_deviator_kPa"] = r.peak_deviator / 1e3;
  j["axial_strain_at_peak"] = r.axial_strain_at_peak;
  j["e50_MPa"] = m.e50 / 1e6;
  j["particles"] = r.particles;
  j["contacts_per_particle"] = r.contacts_per_particle;
  j["listed_pairs_per_particle"] = r.listed_pairs_per_particle;
  j["neighbor_builds"] = r.neighbor_builds;
  j["bonds_installed"] = r.bonds_installed;
  j["bonds_broken"] = r.breaks.size();
  j["steps"] = r.steps;
  j["loading_steps"] = r.loading_steps;
  j["timestep_s"] = r.timestep;
  j["wall_time_s"] = r.wall_time_s;
  j["particle_steps_per_s"] = r.particle_steps_per_s;
  j["threads"] = r.threads;
  j["max_inertial_number"] = r.max_inertial_number;
  if (r.loading_energy.ledger.boundary_work != 0) {  // --energy
    const EnergyBalance& b = r.loading_energy;
    const EnergyLedger& l = b.ledger;
    j["loading_energy_J"] = {{"boundary_work", l.boundary_work},
                             {"stored_change", b.StoredChange()},
                             {"kinetic_end", b.end.kinetic},
                             {"local_damping", l.local_damping},
                             {"contact_slip", l.contact_slip},
                             {"rolling_slip", l.rolling_slip},
                             {"dashpot", l.dashpot},
                             {"platen_slip", l.platen_slip},
                             {"bond_breakage", l.bond_breakage},
                             {"history_dropped", l.history_dropped},
                             {"unaccounted", b.Gap()},
                             {"unaccounted_relative", b.RelativeGap()}};
  }
  j["strain_rate_per_s"] = r.strain_rate;
  j["loading_ramp_strain"] = r.loading_ramp_strain;
  j["specimen_height_m"] = r.specimen_height;
  j["specimen_diameter_m"] = r.specimen_diameter;
  j["porosity_consolidated"] = r.porosity_consolidated;
  nlohmann::json stages = nlohmann::json::array();
  for (const StageSummary& s : r.stages)
    stages.push_back({{"name", s.name}, {"steps", s.steps}, {"wall_time_s", s.wall_time_s}});
  j["stages"] = stages;
  j["warnings"] = r.warnings;
  j["layers"] = r.layers;
  j["peak_grid_tension_kN_per_m"] = r.peak_grid_tension / 1e3;
  j["soil_particles"] = r.soil_particles;
  j["grid_particles"] = r.grid_particles;
  j["soil_removed_for_grid"] = r.soil_removed;
  j["soil_regrown_round_grid"] = r.soil_shrunk;
  j["grid_bonds"] = r.grid_bonds;
  j["grid_mass_scale"] = r.grid_mass_scale;
  j["grid_height_fraction_nominal"] = r.grid_height_nominal;
  j["grid_height_fraction_consolidated"] = r.grid_height_consolidated;
  j["grid_height_fraction_final"] = r.grid_height_final;
  return j;
}

TriaxialResult ReadRunH5(const std::string& path) {
  const H5File f(path, H5File::kRead);
  TriaxialResult r;
  r.peak_deviator = f.ReadDoubleAttribute("/", "peak_deviator_Pa");
  r.axial_strain_at_peak = f.ReadDoubleAttribute("/", "axial_strain_at_peak");
  r.peak_grid_tension = f.ReadDoubleAttribute("/", "peak_grid_tension_N_per_m");
  r.layers = static_cast<int>(f.ReadDoubleAttribute("/", "layers"));
  const auto nspheres = static_cast<size_t>(f.ReadDoubleAttribute("/", "spheres"));
  const nlohmann::json summary = nlohmann::json::parse(f.ReadStringAttribute("/", "summary_json"));
  r.particles = summary.value("particles", size_t{0});
  r.wall_time_s = summary.value("wall_time_s", 0.0);
  auto column = [&](const std::string& name, auto set) {
    const std::vector<double> v = f.ReadDoubles(name);
    if (r.curve.empty()) r.curve.resize(v.size());
    if (v.size() != r.curve.size())
      throw std::runtime_error(path + ": " + name + " has " + std::to_string(v.size()) +
                               " points, the curve " + std::to_string(r.curve.size()));
    for (size_t i = 0; i < v.size(); ++i) set(r.curve[i], v[i]);
  };
  column("/curve/axial_strain", [](CurvePoint& p, double v) { p.axial_strain = v; });
  column("/curve/deviator_stress_Pa", [](CurvePoint& p, double v) { p.deviator_stress = v; });
  column("/curve/volumetric_strain", [](CurvePoint& p, double v) { p.volumetric_strain = v; });
  column("/curve/confining_stress_Pa", [](CurvePoint& p, double v) { p.confining_stress = v; });
  column("/curve/axial_stress_Pa", [](CurvePoint& p, double v) { p.axial_stress = v; });
  column("/curve/coordination_number", [](CurvePoint& p, double v) { p.coordination_number = v; });
  column("/curve/intact_bonds",
         [](CurvePoint& p, double v) { p.intact_bonds = static_cast<size_t>(v); });
  column("/curve/broken_bonds",
         [](CurvePoint& p, double v) { p.broken_bonds = static_cast<size_t>(v); });
  column("/curve/porosity", [](CurvePoint& p, double v) { p.porosity = v; });
  column("/curve/inertial_number", [](CurvePoint& p, double v) { p.inertial_number = v; });
  column("/curve/time_s", [](CurvePoint& p, double v) { p.time = v; });
  for (int l = 0; l < r.layers; ++l) {
    const std::string g = fmt::format("/curve/grid/layer_{}", l + 1);
    column(g + "/max_tension_N_per_m",
           [](CurvePoint& p, double v) { p.layer_max_tension.push_back(v); });
    column(g + "/mean_tension_N_per_m",
           [](CurvePoint& p, double v) { p.layer_mean_tension.push_back(v); });
    column(g + "/broken_bonds",
           [](CurvePoint& p, double v) { p.layer_broken_bonds.push_back(static_cast<size_t>(v)); });
  }
  for (CurvePoint& p : r.curve)
    if (!p.layer_max_tension.empty())
      p.grid_max_tension =
          *std::max_element(p.layer_max_tension.begin(), p.layer_max_tension.end());
  for (size_t k = 0; k < nspheres; ++k) {
    const std::string g = fmt::format("/curve/spheres/sphere_{}", k + 1);
    column(g + "/porosity", [](CurvePoint& p, double v) { p.sphere_porosity.push_back(v); });
    column(g + "/coordination_number",
           [](CurvePoint& p, double v) { p.sphere_coordination.push_back(v); });
  }
  const std::vector<double> bstep = f.ReadDoubles("/bond_breaks/step"),
                            bi = f.ReadDoubles("/bond_breaks/tag_i"),
                            bj = f.ReadDoubles("/bond_breaks/tag_j"),
                            bmode = f.ReadDoubles("/bond_breaks/mode"),
                            bx = f.ReadDoubles("/bond_breaks/x"),
                            by = f.ReadDoubles("/bond_breaks/y"),
                            bz = f.ReadDoubles("/bond_breaks/z");
  for (size_t k = 0; k < bstep.size(); ++k) {
    BondBreak b;
    b.step = static_cast<uint64_t>(bstep[k]);
    b.tag_i = static_cast<uint32_t>(bi.at(k));
    b.tag_j = static_cast<uint32_t>(bj.at(k));
    b.mode = static_cast<BondFailure>(static_cast<int>(bmode.at(k)));
    b.x = bx.at(k);
    b.y = by.at(k);
    b.z = bz.at(k);
    r.breaks.push_back(b);
  }
  auto as = [](const std::vector<double>& v, auto& out) {
    out.resize(v.size());
    for (size_t i = 0; i < v.size(); ++i)
      out[i] = static_cast<std::remove_reference_t<decltype(out[0])>>(v[i]);
  };
  for (int s = 0;; ++s) {
    const std::string g = fmt::format("/snapshots/{:02d}", s);
    if (!f.Exists(g)) break;
    ParticleSnapshot sn;
    sn.axial_strain = f.ReadDoubleAttribute(g, "axial_strain");
    as(f.ReadDoubles(g + "/particles/tag"), sn.tag);
    sn.x = f.ReadDoubles(g + "/particles/x");
    sn.y = f.ReadDoubles(g + "/particles/y");
    sn.z = f.ReadDoubles(g + "/particles/z");
    sn.radius = f.ReadDoubles(g + "/particles/radius");
    sn.vx = f.ReadDoubles(g + "/particles/vx");
    sn.vy = f.ReadDoubles(g + "/particles/vy");
    sn.vz = f.ReadDoubles(g + "/particles/vz");
    as(f.ReadDoubles(g + "/particles/group"), sn.group);
    as(f.ReadDoubles(g + "/contacts/tag_i"), sn.tag_i);
    as(f.ReadDoubles(g + "/contacts/tag_j"), sn.tag_j);
    sn.fn = f.ReadDoubles(g + "/contacts/normal_force_N");
    sn.fs = f.ReadDoubles(g + "/contacts/shear_force_N");
    as(f.ReadDoubles(g + "/contacts/bonded"), sn.bonded);
    r.snapshots.push_back(std::move(sn));
  }
  return r;
}

void WriteTriaxialPlots(const std::string& dir, const TriaxialResult& r, const std::string& title) {
  PlotSeries q{"deviator stress q", {}, {}, "lines", "#d62728"};
  PlotSeries s3{"measured confining stress", {}, {}, "lines", "#1f77b4", 2};
  PlotSeries ev{"volumetric strain (%), compression +", {}, {}, "lines", "#2ca02c"};
  PlotSeries cn{"coordination number", {}, {}, "lines", "#9467bd", 2};
  for (const CurvePoint& p : r.curve) {
    const double e = 100 * p.axial_strain;
    q.x.push_back(e);
    q.y.push_back(p.deviator_stress / 1e3);
    s3.x.push_back(e);
    s3.y.push_back(p.confining_stress / 1e3);
    ev.x.push_back(e);
    ev.y.push_back(100 * p.volumetric_strain);
    cn.x.push_back(e);
    cn.y.push_back(p.coordination_number);
  }
  PlotFigure f{title, "axial strain (%)", "stress (kPa)", {q, s3}};
  f.ymin = 0;
  RenderFigure(f, dir, "curve");
  PlotFigure g{title, "axial strain (%)", "volumetric strain (%), coordination number", {ev, cn}};
  RenderFigure(g, dir, "volumetric");
}

void WriteRunH5(const std::string& path, const TriaxialResult& r, const std::string& params_toml) {
  H5File f(path, H5File::kCreate);
  auto col = [&](auto get) {
    std::vector<double> v;
    for (const CurvePoint& p : r.curve) v.push_back(get(p));
    return v;
  };
  f.Write("/curve/axial_strain", col([](const CurvePoint& p) { return p.axial_strain; }));
  f.Write("/curve/deviator_stress_Pa", col([](const CurvePoint& p) { return p.deviator_stress; }));
  f.Write("/curve/volumetric_strain", col([](const CurvePoint& p) { return p.volumetric_strain; }));
  f.Write("/curve/confining_stress_Pa",
          col([](const CurvePoint& p) { return p.confining_stress; }));
  f.Write("/curve/axial_stress_Pa", col([](const CurvePoint& p) { return p.axial_stress; }));
  f.Write("/curve/coordination_number",
          col([](const CurvePoint& p) { return p.coordination_number; }));
  f.Write("/curve/intact_bonds", col([](const CurvePoint& p) { return double(p.intact_bonds); }));
  f.Write("/curve/broken_bonds", col([](const CurvePoint& p) { return double(p.broken_bonds); }));
  f.Write("/curve/porosity", col([](const CurvePoint& p) { return p.porosity; }));
  f.Write("/curve/inertial_number", col([](const CurvePoint& p) { return p.inertial_number; }));
  f.Write("/curve/time_s", col([](const CurvePoint& p) { return p.time; }));
  for (int l = 0; l < r.layers; ++l) {
    const std::string g = fmt::format("/curve/grid/layer_{}", l + 1);
    f.Write(g + "/max_tension_N_per_m",
            col([l](const CurvePoint& p) { return p.layer_max_tension.at(l); }));
    f.Write(g + "/mean_tension_N_per_m",
            col([l](const CurvePoint& p) { return p.layer_mean_tension.at(l); }));
    f.Write(g + "/broken_bonds",
            col([l](const CurvePoint& p) { return double(p.layer_broken_bonds.at(l)); }));
  }
  const size_t nspheres = r.curve.empty() ? 0 : r.curve[0].sphere_porosity.size();
  for (size_t k = 0; k < nspheres; ++k) {
    const std::string g = fmt::format("/curve/spheres/sphere_{}", k + 1);
    f.Write(g + "/porosity", col([k](const CurvePoint& p) { return p.sphere_porosity.at(k); }));
    f.Write(g + "/coordination_number",
            col([k](const CurvePoint& p) { return p.sphere_coordination.at(k); }));
  }
  f.Attribute("/", "params_toml", params_toml);
  f.Attribute("/", "summary_json", SummaryJson(r).dump());
  // Exact copies of what summary_json rounds to kPa, for ReadRunH5.
  f.Attribute("/", "peak_deviator_Pa", r.peak_deviator);
  f.Attribute("/", "axial_strain_at_peak", r.axial_strain_at_peak);
  f.Attribute("/", "peak_grid_tension_N_per_m", r.peak_grid_tension);
  f.Attribute("/", "layers", static_cast<double>(r.layers));
  f.Attribute("/", "spheres", static_cast<double>(nspheres));
  std::vector<uint64_t> bstep;
  std::vector<uint32_t> bi, bj;
  std::vector<uint8_t> bmode;
  std::vector<double> bx, by, bz;
  for (const BondBreak& b : r.breaks) {
    bstep.push_back(b.step);
    bi.push_back(b.tag_i);
    bj.push_back(b.tag_j);
    bmode.push_back(static_cast<uint8_t>(b.mode));
    bx.push_back(b.x);
    by.push_back(b.y);
    bz.push_back(b.z);
  }
  f.Write("/bond_breaks/step", bstep);
  f.Write("/bond_breaks/tag_i", bi);
  f.Write("/bond_breaks/tag_j", bj);
  f.Write("/bond_breaks/mode", bmode);  // 1 tensile, 2 shear
  f.Write("/bond_breaks/x", bx);
  f.Write("/bond_breaks/y", by);
  f.Write("/bond_breaks/z", bz);
  for (size_t s = 0; s < r.snapshots.size(); ++s) {
    const ParticleSnapshot& sn = r.snapshots[s];
    const std::string g = fmt::format("/snapshots/{:02d}", s);
    f.Group(g);
    f.Attribute(g, "axial_strain", sn.axial_strain);
    f.Write(g + "/particles/tag", sn.tag);
    f.Write(g + "/particles/x", sn.x);
    f.Write(g + "/particles/y", sn.y);
    f.Write(g + "/particles/z", sn.z);
    f.Write(g + "/particles/radius", sn.radius);
    f.Write(g + "/particles/vx", sn.vx);
    f.Write(g + "/particles/vy", sn.vy);
    f.Write(g + "/particles/vz", sn.vz);
    f.Write(g + "/particles/group", sn.group);
    f.Write(g + "/contacts/tag_i", sn.tag_i);
    f.Write(g + "/contacts/tag_j", sn.tag_j);
    f.Write(g + "/contacts/normal_force_N", sn.fn);
    f.Write(g + "/contacts/shear_force_N", sn.fs);
    f.Write(g + "/contacts/bonded", sn.bonded);
    // Contact midpoints and kind (0 soil-soil, 1 soil-grid, 2 grid-grid).
    std::unordered_map<uint32_t, size_t> at;
    for (size_t i = 0; i < sn.tag.size(); ++i) at[sn.tag[i]] = i;
    std::vector<double> cx, cy, cz;
    std::vector<uint8_t> kind;
    for (size_t k = 0; k < sn.tag_i.size(); ++k) {
      const size_t i = at.at(sn.tag_i[k]), j = at.at(sn.tag_j[k]);
      cx.push_back(0.5 * (sn.x[i] + sn.x[j]));
      cy.push_back(0.5 * (sn.y[i] + sn.y[j]));
      cz.push_back(0.5 * (sn.z[i] + sn.z[j]));
      kind.push_back(static_cast<uint8_t>(sn.group[i] + sn.group[j]));
    }
    f.Write(g + "/contacts/x", cx);
    f.Write(g + "/contacts/y", cy);
    f.Write(g + "/contacts/z", cz);
    f.Write(g + "/contacts/kind", kind);
  }
}

}  // namespace demcal
