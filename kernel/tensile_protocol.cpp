#include "tensile_protocol.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <sstream>

namespace demcal {

bool TensileOptions::IsValid(std::string* error) const {
  if (!grid.IsValid(error) || !system.IsValid(error)) return false;
  std::ostringstream s;
  if (ribs < 1)
    s << "the strip needs at least one rib";
  else if (apertures < 2)
    s << "the strip needs at least two apertures";
  else if (!(strain_rate > 0))
    s << "strain rate must be positive";
  else if (!(max_strain > 0 && max_strain < 2))
    s << "max strain must be in (0, 2)";
  else if (record_points < 2)
    s << "record_points must be at least 2";
  if (s.str().empty()) return true;
  if (error) *error = s.str();
  return false;
}

TensileResult RunTensileTest(const MicroParameters& gp, const TensileOptions& o,
                             const ProgressFn& progress) {
  std::string err;
  if (!o.IsValid(&err)) throw std::invalid_argument(err);
  if (!gp.IsValid(&err)) throw std::invalid_argument("[geogrid] " + err);
  const auto t0 = std::chrono::steady_clock::now();
  const GeogridStrip strip = BuildGeogridStrip(o.grid, o.ribs, o.apertures);
  ParticleData p;
  for (size_t i = 0; i < strip.grid.x.size(); ++i) {
    p.Add(strip.grid.x[i], strip.grid.y[i], 0.0, o.grid.particle_radius, gp.density, Group::kGrid);
    const double v = 0.5 * o.strain_rate * strip.length;
    if (strip.clamp_left[i]) {
      p.fixed[i] = 1;
      p.vx[i] = -v;
    }
    if (strip.clamp_right[i]) {
      p.fixed[i] = 1;
      p.vx[i] = v;
    }
  }
  CylinderCell far;
  far.bottom.position = -1;
  far.top.position = 1;
  far.side.position = 10;
  DemSystem sys(std::move(p), SingleMaterialModel(gp), far, o.system);
  TensileResult r;
  r.bonds = sys.InstallBonds(0.05, Group::kGrid, Group::kGrid);
  r.particles = sys.particles().size();
  r.ribs = o.ribs;
  r.length_m = strip.length;
  r.width_m = strip.width;
  // Steps to max strain (dt is fixed after the first rebuild).
  sys.Step();
  const uint64_t est = static_cast<uint64_t>(o.max_strain / o.strain_rate / sys.timestep());
  const uint64_t every = std::max<uint64_t>(1, est / o.record_points);
  auto measure = [&]() {
    const ParticleData& q = sys.particles();
    double xl = 0, xr = 0, f = 0;
    int nl = 0, nr = 0;
    for (size_t i = 0; i < q.size(); ++i) {
      const uint32_t t = q.tag[i];
      if (strip.clamp_right[t]) {
        xr += q.x[i];
        ++nr;
        f -= q.fx[i];  // the strip pulls the right clamp back (-x)
      } else if (strip.clamp_left[t]) {
        xl += q.x[i];
        ++nl;
      }
    }
    TensilePoint pt;
    // Positions moved one step past the forces: subtract that step.
    const double v = 0.5 * o.strain_rate * strip.length;
    const double len = (xr / nr - xl / nl) - 2 * v * sys.timestep();
    pt.strain = (len - strip.length) / strip.length;
    pt.tension_kn_per_m = f / strip.width / 1e3;
    const ContactCounts cc = sys.CountContacts();
    pt.intact_bonds = cc.bonded;
    pt.broken_bonds = sys.bond_breaks().size();
    return pt;
  };
  r.curve.push_back(measure());
  uint64_t k = 1;
  while (true) {
    sys.Step();
    ++k;
    if (k % every) continue;
    const TensilePoint pt = measure();
    r.curve.push_back(pt);
    if (pt.tension_kn_per_m > r.ultimate_tension_kn_per_m) {
      r.ultimate_tension_kn_per_m = pt.tension_kn_per_m;
      r.strain_at_ultimate = pt.strain;
    }
    if (progress && (k / every) % 20 == 0) {
      std::ostringstream d;
      d << "strain " << 100 * pt.strain << "%, tension " << pt.tension_kn_per_m << " kN/m";
      progress({"tensile", pt.strain / o.max_strain, d.str()});
    }
    const bool failed =
        pt.broken_bonds > 0 && pt.tension_kn_per_m < 0.2 * r.ultimate_tension_kn_per_m;
    if (failed || pt.strain >= o.max_strain) break;
  }
  r.breaks = sys.bond_breaks();
  r.steps = sys.step_count();
  r.timestep = sys.timestep();
  r.wall_time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return r;
}

}  // namespace demcal
