#include "specimen.h"

#include <chrono>
#include <cmath>
#include <iomanip>
#include <sstream>
#include <stdexcept>

#include "dem_system.h"
#include "physics_version.h"

namespace demcal {

bool SpecimenGeometry::IsValid(std::string* error) const {
  std::ostringstream s;
  if (!(diameter > 0 && height > 0))
    s << "specimen diameter and height must be positive (got " << diameter << " m, " << height
      << " m)";
  else if (!(radius_min > 0 && radius_max >= radius_min))
    s << "particle radii must satisfy 0 < radius_min <= radius_max (got " << radius_min << ", "
      << radius_max << " m)";
  else if (!(scale > 0))
    s << "scale = " << scale << " must be positive";
  else if (DiameterRatio() < kMinDiameterRatio)
    s << "scale = " << scale << " puts only " << DiameterRatio()
      << " of the largest particles (diameter " << 2 * radius_max * scale << " m) across the "
      << diameter << " m specimen, below the limit " << kMinDiameterRatio
      << " (a wall of single grains, not a specimen); use a smaller --scale";
  if (s.str().empty()) return true;
  if (error) *error = s.str();
  return false;
}

double SpecimenGeometry::DiameterRatio() const { return diameter / (2 * radius_max * scale); }

double SpecimenGeometry::ExpectedParticles(double porosity) const {
  const double a = radius_min * scale, b = radius_max * scale;
  // E[r^3] for r uniform in [a, b].
  const double er3 = (b == a) ? a * a * a : (std::pow(b, 4) - std::pow(a, 4)) / (4 * (b - a));
  const double v = M_PI * 0.25 * diameter * diameter * height;
  return (1 - porosity) * v / (4.0 / 3.0 * M_PI * er3);
}

bool PackingOptions::IsValid(std::string* error) const {
  if (!geometry.IsValid(error)) return false;
  std::ostringstream s;
  if (!(porosity >= kPorosityMin && porosity <= kPorosityMax))
    s << "porosity = " << porosity << " is outside what the packing generator reaches, ["
      << kPorosityMin << ", " << kPorosityMax
      << "]: it seats at about 0.36-0.41 whatever is asked, and the porosity only sets the "
         "particle count, so the specimen would be "
      << (porosity > kPorosityMax ? "far smaller than" : "forced larger than") << " "
      << geometry.diameter * 1e3 << " x " << geometry.height * 1e3
      << " mm; give a porosity inside the range";
  else if (!(density > 0))
    s << "density = " << density << " kg/m^3 must be positive";
  else if (!(effective_modulus > 0))
    s << "effective_modulus = " << effective_modulus << " Pa must be positive";
  else if (!(seating_stress > 0))
    s << "seating_stress = " << seating_stress << " Pa must be positive";
  else if (!(friction >= 0))
    s << "packing friction must be >= 0";
  else if (growth_steps < 1)
    s << "growth_steps must be at least 1";
  else if (geometry.ExpectedParticles(porosity) < kMinParticles)
    s << "only " << geometry.ExpectedParticles(porosity) << " particles would fit, below the "
      << kMinParticles << " a specimen needs; use a smaller --scale";
  else if (geometry.ExpectedParticles(porosity) > 5e6)
    s << geometry.ExpectedParticles(porosity)
      << " particles is more than demcal handles on one machine; use a larger --scale";
  if (s.str().empty()) return true;
  if (error) *error = s.str();
  return false;
}

std::vector<std::string> PackingOptions::Warnings() const {
  std::vector<std::string> w;
  std::ostringstream s;
  const double ratio = geometry.DiameterRatio();
  if (ratio < kAstmDiameterRatio) {
    s << std::setprecision(3) << "the specimen is " << ratio
      << " largest-particle diameters across (scale " << geometry.scale << "), below the "
      << kAstmDiameterRatio
      << " the triaxial standards ask of a lab specimen (ASTM D4767: largest particle under 1/6 "
         "of the diameter); boundary layers are a large share of it";
    w.push_back(s.str());
    s.str("");
  }
  if (porosity > kLoosePorosity) {
    const double shrink = (1 - porosity) / (1 - kSeatedPorosity);
    s << std::setprecision(3) << "porosity = " << porosity
      << " gives fewer particles than the packing needs to fill the cell: it seats at about "
      << kSeatedPorosity << ", so the specimen shrinks to about " << 100 * shrink
      << "% of its volume";
    w.push_back(s.str());
  }
  return w;
}

std::string PackingOptions::Key() const {
  std::ostringstream s;
  // 10 significant digits: values that differ only in the last bits (61.8e-3
  // vs 61.8 * 1e-3) name the same packing.
  s << std::setprecision(10) << "packing-v2 D=" << geometry.diameter << " H=" << geometry.height
    << " rmin=" << geometry.radius_min << " rmax=" << geometry.radius_max
    << " scale=" << geometry.scale << " n=" << porosity << " rho=" << density
    << " E=" << effective_modulus << " kappa=" << stiffness_ratio << " mu=" << friction
    << " seat=" << seating_stress << " tol=" << tolerance << " ub=" << max_unbalanced
    << " growth=" << growth_steps << " max=" << max_steps << " seed=" << seed
    << PhysicsVersionTag();
  return s.str();
}

Packing GeneratePacking(const PackingOptions& o, const ProgressFn& progress,
                        const std::function<void(const DemSystem&)>& each_step) {
  std::string err;
  if (!o.IsValid(&err)) throw std::invalid_argument(err);
  const auto t0 = std::chrono::steady_clock::now();
  const SpecimenGeometry& g = o.geometry;
  const double R = 0.5 * g.diameter, H = g.height;
  const double rmin = g.radius_min * g.scale, rmax = g.radius_max * g.scale;
  const size_t n = static_cast<size_t>(std::llround(g.ExpectedParticles(o.porosity)));
  SplitMix64 rng(o.seed);
  std::vector<double> rfinal(n);
  for (auto& r : rfinal) r = rmin + (rmax - rmin) * rng.Uniform();

  // Random sequential placement at half radius (volume fraction ~7%), on a
  // grid so each trial checks only nearby particles.
  const double s0 = 0.5;
  const double cell = 2 * rmax * s0;
  const int nxy = static_cast<int>(2 * R / cell) + 1, nz = static_cast<int>(H / cell) + 1;
  std::vector<std::vector<uint32_t>> grid(static_cast<size_t>(nxy) * nxy * nz);
  auto cell_of = [&](double x, double y, double z, int* c) {
    c[0] = std::min(nxy - 1, static_cast<int>((x + R) / cell));
    c[1] = std::min(nxy - 1, static_cast<int>((y + R) / cell));
    c[2] = std::min(nz - 1, static_cast<int>(z / cell));
  };
  ParticleData p;
  for (size_t k = 0; k < n; ++k) {
    const double r = rfinal[k] * s0;
    bool placed = false;
    for (int attempt = 0; attempt < 10000 && !placed; ++attempt) {
      const double rr = (R - r) * std::sqrt(rng.Uniform());
      const double th = 2 * M_PI * rng.Uniform();
      const double x = rr * std::cos(th), y = rr * std::sin(th);
      const double z = r + (H - 2 * r) * rng.Uniform();
      int c[3];
      cell_of(x, y, z, c);
      bool ok = true;
      for (int dz = -1; dz <= 1 && ok; ++dz)
        for (int dy = -1; dy <= 1 && ok; ++dy)
          for (int dx = -1; dx <= 1 && ok; ++dx) {
            const int a = c[0] + dx, b = c[1] + dy, e = c[2] + dz;
            if (a < 0 || b < 0 || e < 0 || a >= nxy || b >= nxy || e >= nz) continue;
            for (uint32_t m : grid[(static_cast<size_t>(e) * nxy + b) * nxy + a]) {
              const double ddx = p.x[m] - x, ddy = p.y[m] - y, ddz = p.z[m] - z;
              const double reach = p.radius[m] + r;
              if (ddx * ddx + ddy * ddy + ddz * ddz < reach * reach) {
                ok = false;
                break;
              }
            }
          }
      if (!ok) continue;
      grid[(static_cast<size_t>(c[2]) * nxy + c[1]) * nxy + c[0]].push_back(
          static_cast<uint32_t>(p.size()));
      p.Add(x, y, z, r, o.density);
      placed = true;
    }
    if (!placed)
      throw std::runtime_error("could not place particle " + std::to_string(k) + " of " +
                               std::to_string(n) +
                               "; the porosity is too low for random placement");
  }
  // Masses of the full-size particles, so the time step holds throughout.
  for (size_t i = 0; i < n; ++i) {
    p.mass[i] = o.density * 4.0 / 3.0 * M_PI * std::pow(rfinal[i], 3);
    p.inertia[i] = 0.4 * p.mass[i] * rfinal[i] * rfinal[i];
  }

  MicroParameters m;
  m.effective_modulus = o.effective_modulus;
  m.stiffness_ratio = o.stiffness_ratio;
  m.friction = 0.0;  // frictionless growth gives an even, isotropic fabric
  m.damping = 0.7;
  m.bond_effective_modulus = 0;
  PhysicsModel model = SingleMaterialModel(m);
  CylinderCell cellw;
  cellw.bottom.position = 0;
  cellw.top.position = H;
  cellw.side.position = R;
  cellw.servo.max_speed = 0.05 * g.scale;
  SystemOptions so;
  so.threads = o.threads;
  DemSystem sys(std::move(p), model, cellw, so);

  // Radius expansion to the full radii with fixed walls.
  for (int s = 1; s <= o.growth_steps; ++s) {
    const double f = s0 + (1 - s0) * static_cast<double>(s) / o.growth_steps;
    const double fprev = s0 + (1 - s0) * static_cast<double>(s - 1) / o.growth_steps;
    ParticleData& q = sys.particles();
    for (size_t i = 0; i < q.size(); ++i) q.radius[i] = rfinal[q.tag[i]] * f;
    sys.NoteRadiusGrowth(rmax * (f - fprev));
    sys.Step();
    if (each_step) each_step(sys);
    if (progress && s % 500 == 0) progress({"pack", 0.5 * s / o.growth_steps, "radius expansion"});
  }
  // Seating: all walls servo-controlled to a low isotropic stress.
  m.friction = o.friction;
  sys.SetModel(SingleMaterialModel(m));
  for (Wall* w : {&sys.cell().bottom, &sys.cell().top, &sys.cell().side}) {
    w->mode = WallMode::kServo;
    w->target_stress = o.seating_stress;
  }
  uint64_t steps = 0;
  for (; steps < o.max_steps; ++steps) {
    sys.Step();
    if (each_step) each_step(sys);
    if (steps % 200 == 199) {
      const CylinderCell& c = sys.cell();
      const double ea = std::fabs(c.AxialStress() / o.seating_stress - 1);
      const double er = std::fabs(c.RadialStress() / o.seating_stress - 1);
      const double ub = sys.UnbalancedForceRatio();
      if (progress && steps % 2000 == 1999) {
        std::ostringstream d;
        d << "seating: axial " << c.AxialStress() / 1e3 << " kPa, radial " << c.RadialStress() / 1e3
          << " kPa, unbalanced " << ub;
        progress({"pack", 0.5 + 0.5 * std::min(1.0, steps / 40000.0), d.str()});
      }
      if (ea < o.tolerance && er < o.tolerance && ub < o.max_unbalanced) break;
    }
  }
  if (steps >= o.max_steps)
    throw SimulationError("packing did not reach the seating stress in " +
                          std::to_string(o.max_steps) +
                          " steps; raise max_steps or check the moduli");

  Packing out;
  const ParticleData& q = sys.particles();
  // Stored in tag order so a packing does not depend on internal ordering.
  out.x.resize(q.size());
  out.y.resize(q.size());
  out.z.resize(q.size());
  out.radius.resize(q.size());
  for (size_t i = 0; i < q.size(); ++i) {
    const uint32_t t = q.tag[i];
    out.x[t] = q.x[i];
    out.y[t] = q.y[i];
    out.z[t] = q.z[i];
    out.radius[t] = q.radius[i];
  }
  const CylinderCell& c = sys.cell();
  out.cell_height = c.Height();
  out.cell_radius = c.Radius();
  out.z_bottom = c.bottom.position;
  double vs = 0;
  for (double r : out.radius) vs += 4.0 / 3.0 * M_PI * r * r * r;
  out.porosity = 1 - vs / c.Volume();
  out.steps = sys.step_count();
  out.wall_time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return out;
}

}  // namespace demcal
