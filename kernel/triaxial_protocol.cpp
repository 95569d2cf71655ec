#include "triaxial_protocol.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <sstream>

namespace demcal {

namespace {
double Seconds(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

// Brings the walls to `target` under servo control until the stresses are
// within `tol` and the unbalanced-force ratio below `unbalanced`.
uint64_t Settle(DemSystem& sys, double target, double tol, double unbalanced, uint64_t max_steps,
                const ProgressFn& progress, const char* stage) {
  for (Wall* w : {&sys.cell().bottom, &sys.cell().top, &sys.cell().side}) {
    w->mode = WallMode::kServo;
    w->target_stress = target;
  }
  uint64_t s = 0;
  for (; s < max_steps; ++s) {
    sys.Step();
    if (s % 100 != 99) continue;
    const CylinderCell& c = sys.cell();
    const double ea = std::fabs(c.AxialStress() / target - 1);
    const double er = std::fabs(c.RadialStress() / target - 1);
    const double ub = sys.UnbalancedForceRatio();
    if (progress && s % 2000 == 1999) {
      std::ostringstream d;
      d << "axial " << c.AxialStress() / 1e3 << " kPa, radial " << c.RadialStress() / 1e3
        << " kPa, unbalanced " << ub;
      progress({stage, std::min(1.0, s / 30000.0), d.str()});
    }
    if (ea < tol && er < tol && ub < unbalanced) return s + 1;
  }
  throw SimulationError(std::string(stage) + " did not reach " + std::to_string(target / 1e3) +
                        " kPa within " + std::to_string(max_steps) +
                        " steps; check the moduli or raise the step limit");
}

// The model while the soil is placed round the grid: soil-soil and soil-grid
// pairs at `friction` and no pair effect, frictionless platens, as the plain
// packing was made; the ribs keep their own law.
PhysicsModel PlacementModel(const PhysicsModel& model, double friction) {
  PhysicsModel m = model;
  const int s = static_cast<int>(Group::kSoil), g = static_cast<int>(Group::kGrid);
  for (auto [a, b] : {std::pair{s, s}, std::pair{s, g}, std::pair{g, s}}) {
    m.pair[a][b].friction = friction;
    m.pair[a][b].effects = PairEffectParams{};
  }
  m.platen_friction = 0;
  return m;
}

// The soil particles shrunk to make room for the ribs grow back to their
// packing radii within fixed walls, pushing their neighbours aside, so the
// soil keeps the plain specimen's solid volume round the grid (as clay
// compacted on a grid in the lab does). Returns how many were shrunk.
size_t RefillAroundGrid(DemSystem& sys, const std::vector<double>& start_radius_of_tag, int steps,
                        const ProgressFn& progress) {
  ParticleData& p = sys.particles();
  std::vector<double> full(start_radius_of_tag.size());
  size_t shrunk = 0;
  double max_growth = 0;
  for (size_t i = 0; i < p.size(); ++i) {
    const uint32_t t = p.tag[i];
    full[t] = p.radius[i];
    if (start_radius_of_tag[t] < p.radius[i]) {
      ++shrunk;
      max_growth = std::max(max_growth, p.radius[i] - start_radius_of_tag[t]);
    }
  }
  if (shrunk == 0) return 0;
  for (Wall* w : {&sys.cell().bottom, &sys.cell().top, &sys.cell().side}) {
    w->mode = WallMode::kFixed;
    w->velocity = 0;
  }
  sys.RequestRebuild();  // the first step lists the pairs at the shrunk radii
  for (int s = 0; s <= steps; ++s) {
    const double f = static_cast<double>(s) / steps;
    ParticleData& q = sys.particles();
    for (size_t i = 0; i < q.size(); ++i) {
      const double r0 = start_radius_of_tag[q.tag[i]];
      q.radius[i] = r0 + (full[q.tag[i]] - r0) * f;
    }
    if (s > 0) sys.NoteRadiusGrowth(max_growth / steps);
    sys.Step();
    if (progress && s % 500 == 0)
      progress({"grid-refill", static_cast<double>(s) / steps, "soil regrowing round the ribs"});
  }
  sys.RequestRebuild();
  return shrunk;
}

struct GridTensionSample {
  std::vector<double> max, mean;  // per layer [N/m]
  std::vector<size_t> broken;
};

GridTensionSample MeasureGridTension(const DemSystem& sys, const std::vector<int8_t>& layer_of_tag,
                                     int layers, double aperture) {
  GridTensionSample g;
  g.max.assign(layers, 0.0);
  g.mean.assign(layers, 0.0);
  g.broken.assign(layers, 0);
  std::vector<size_t> count(layers, 0);
  const NeighborList& nl = sys.pairs();
  const ParticleData& p = sys.particles();
  const uint8_t grid = static_cast<uint8_t>(Group::kGrid);
  for (size_t k = 0; k < nl.pairs(); ++k) {
    if (!(nl.flags[k] & kBonded)) continue;
    const uint32_t i = nl.row_of[k], j = nl.col[k];
    if (p.group[i] != grid || p.group[j] != grid) continue;
    const int l = layer_of_tag[p.tag[i]];
    const double t = nl.state[k].bond.fn / aperture;
    if (count[l] == 0 || t > g.max[l]) g.max[l] = t;
    g.mean[l] += t;
    ++count[l];
  }
  for (int l = 0; l < layers; ++l)
    if (count[l]) g.mean[l] /= count[l];
  for (const BondBreak& b : sys.bond_breaks())
    if (b.group_i == grid && b.group_j == grid) ++g.broken[layer_of_tag[b.tag_i]];
  return g;
}

std::vector<double> GridHeights(const DemSystem& sys, const std::vector<int8_t>& layer_of_tag,
                                int layers) {
  std::vector<double> z(layers, 0.0);
  std::vector<size_t> n(layers, 0);
  const ParticleData& p = sys.particles();
  for (size_t i = 0; i < p.size(); ++i) {
    const int l = layer_of_tag[p.tag[i]];
    if (l < 0) continue;
    z[l] += p.z[i];
    ++n[l];
  }
  const CylinderCell& c = sys.cell();
  for (int l = 0; l < layers; ++l) z[l] = (z[l] / n[l] - c.bottom.position) / c.Height();
  return z;
}

ParticleSnapshot TakeSnapshot(const DemSystem& sys, double strain) {
  ParticleSnapshot s;
  s.axial_strain = strain;
  const ParticleData& p = sys.particles();
  s.tag = p.tag;
  s.x = p.x;
  s.y = p.y;
  s.z = p.z;
  s.radius = p.radius;
  s.vx = p.vx;
  s.vy = p.vy;
  s.vz = p.vz;
  s.group = p.group;
  const NeighborList& nl = sys.pairs();
  for (size_t k = 0; k < nl.pairs(); ++k) {
    if (!(nl.flags[k] & (kTouching | kBonded))) continue;
    double fn, fs;
    sys.PairForce(k, &fn, &fs);
    s.tag_i.push_back(p.tag[nl.row_of[k]]);
    s.tag_j.push_back(p.tag[nl.col[k]]);
    s.fn.push_back(fn);
    s.fs.push_back(fs);
    s.bonded.push_back((nl.flags[k] & kBonded) ? 1 : 0);
  }
  return s;
}
}  // namespace

bool TriaxialOptions::IsValid(std::string* error) const {
  if (!system.IsValid(error)) return false;
  std::ostringstream s;
  if (!(sigma3 > 0))
    s << "sigma3 = " << sigma3 / 1e3 << " kPa must be positive";
  else if (!(axial_strain > 0 && axial_strain < 0.6))
    s << "axial strain " << axial_strain
      << " must be in (0, 0.6); give it as a fraction (0.15 = 15%)";
  else if (!(strain_rate >= 0))
    s << "strain rate " << strain_rate << " 1/s must be >= 0 (0 = automatic)";
  else if (!(target_inertial_number > 0 && target_inertial_number < 0.1))
    s << "target inertial number must be in (0, 0.1)";
  else if (!(loading_ramp_strain >= 0 && loading_ramp_strain < 0.5 * axial_strain))
    s << "loading ramp strain " << loading_ramp_strain << " must be in [0, half the axial strain "
      << 0.5 * axial_strain << "); give it as a fraction (0.002 = 0.2%)";
  else if (!(density > 0))
    s << "density must be positive";
  else if (!(bond_gap_ratio >= 0))
    s << "bond gap ratio must be >= 0";
  else if (record_points < 2)
    s << "record_points must be at least 2";
  else if (layers < 0 || layers > 10)
    s << "layers = " << layers << " must be between 0 (plain soil) and 10";
  else if (layers > 0 && !grid.IsValid(nullptr))
    s << "invalid geogrid options (aperture must be a multiple of the particle diameter)";
  else if (!(grid_density > 0))
    s << "grid density must be positive";
  else if (!(max_particle_steps >= 0))
    s << "max_particle_steps must be >= 0 (0 = no limit)";
  else if (grid_refill_steps < 0)
    s << "grid_refill_steps = " << grid_refill_steps << " must be >= 0 (0 = remove, no refill)";
  else if (!(grid_refill_min_fraction > 0 && grid_refill_min_fraction <= 1))
    s << "grid_refill_min_fraction = " << grid_refill_min_fraction << " must be in (0, 1]";
  else if (std::isnan(grid_placement_friction))
    s << "grid_placement_friction must be a number (negative = the model's own friction)";
  for (const MeasuringSphereSpec& m : measuring_spheres)
    if (s.str().empty() && !(m.radius > 0 && m.height_fraction > 0 && m.height_fraction < 1))
      s << "a measuring sphere needs a positive radius and a height fraction in (0, 1)";
  for (double e : snapshot_strains)
    if (s.str().empty() && !(e >= 0 && e <= axial_strain))
      s << "snapshot strain " << e << " is outside [0, " << axial_strain << "]";
  if (s.str().empty()) return true;
  if (error) *error = s.str();
  return false;
}

ParticleData ParticlesFromPacking(const Packing& packing, double density) {
  ParticleData p;
  for (size_t i = 0; i < packing.size(); ++i)
    p.Add(packing.x[i], packing.y[i], packing.z[i], packing.radius[i], density);
  return p;
}

ParticleData ReinforcedParticles(const Packing& packing, double soil_density, int layers,
                                 const GeogridOptions& grid, double grid_density,
                                 std::vector<int8_t>* layer_of_tag, size_t* soil_removed,
                                 std::vector<double>* start_radius_of_tag,
                                 double min_start_fraction) {
  const GeogridLayer layer = BuildGeogridLayer(grid, packing.cell_radius - grid.edge_clearance);
  const std::vector<double> heights =
      GeogridLayerHeights(layers, packing.z_bottom, packing.cell_height);
  const double rg = grid.particle_radius;
  ParticleData p;
  layer_of_tag->clear();
  *soil_removed = 0;
  if (start_radius_of_tag) start_radius_of_tag->clear();
  for (size_t i = 0; i < packing.size(); ++i) {
    const double r = packing.radius[i];
    // Largest radius that clears every grid particle (r if none is touched).
    double fit = r;
    for (double zl : heights) {
      if (std::fabs(packing.z[i] - zl) >= r + rg) continue;
      for (size_t g = 0; g < layer.x.size(); ++g) {
        const double dx = packing.x[i] - layer.x[g], dy = packing.y[i] - layer.y[g],
                     dz = packing.z[i] - zl;
        const double d2 = dx * dx + dy * dy + dz * dz;
        if (d2 < (r + rg) * (r + rg)) fit = std::min(fit, std::sqrt(d2) - rg);
      }
    }
    const bool overlaps = fit < r;
    // A particle that can shrink to clear the ribs stays and regrows later;
    // one centred (nearly) on a rib has to go.
    if (overlaps && !(start_radius_of_tag && fit >= min_start_fraction * r)) {
      ++*soil_removed;
      continue;
    }
    p.Add(packing.x[i], packing.y[i], packing.z[i], r, soil_density);
    layer_of_tag->push_back(-1);
    if (start_radius_of_tag) start_radius_of_tag->push_back(overlaps ? 0.999 * fit : r);
  }
  for (int l = 0; l < layers; ++l)
    for (size_t g = 0; g < layer.x.size(); ++g) {
      p.Add(layer.x[g], layer.y[g], heights[l], rg, grid_density, Group::kGrid);
      layer_of_tag->push_back(static_cast<int8_t>(l));
      if (start_radius_of_tag) start_radius_of_tag->push_back(rg);
    }
  return p;
}

CylinderCell CellFromPacking(const Packing& packing) {
  CylinderCell c;
  c.bottom.position = packing.z_bottom;
  c.top.position = packing.z_bottom + packing.cell_height;
  c.side.position = packing.cell_radius;
  return c;
}

double StrainRateForInertialNumber(double target, double mean_diameter, double density,
                                   double sigma3) {
  return target * std::sqrt(sigma3 / density) / mean_diameter;
}

TriaxialResult RunTriaxial(const Packing& packing, const PhysicsModel& model,
                           const TriaxialOptions& o, const ProgressFn& progress) {
  std::string err;
  if (!o.IsValid(&err)) throw std::invalid_argument(err);
  TriaxialResult res;
  res.threads = o.system.threads;
  CylinderCell cell = CellFromPacking(packing);
  cell.servo = o.servo;
  std::vector<int8_t> layer_of_tag;
  std::vector<double> start_radius;  // per tag, for the grid refill
  ParticleData particles;
  if (o.layers > 0) {
    particles = ReinforcedParticles(
        packing, o.density, o.layers, o.grid, o.grid_density, &layer_of_tag, &res.soil_removed,
        o.grid_refill_steps > 0 ? &start_radius : nullptr, o.grid_refill_min_fraction);
  } else {
    particles = ParticlesFromPacking(packing, o.density);
    layer_of_tag.assign(particles.size(), -1);
  }
  // Soil-only measures: the grid is not part of the soil skeleton.
  double dsum = 0, vsolid = 0;
  for (size_t i = 0; i < particles.size(); ++i) {
    const double r = particles.radius[i];
    vsolid += 4.0 / 3.0 * M_PI * r * r * r;
    if (particles.group[i] == static_cast<uint8_t>(Group::kSoil)) {
      dsum += 2 * r;
      ++res.soil_particles;
    } else {
      ++res.grid_particles;
    }
  }
  const double dmean = dsum / res.soil_particles;
  res.layers = o.layers;
  res.sigma3 = o.sigma3;
  DemSystem sys(std::move(particles), model, cell, o.system);
  const double rho_eff = o.density * o.system.mass_scale;
  res.particles = sys.particles().size();
  res.strain_rate = o.strain_rate > 0 ? o.strain_rate
                                      : StrainRateForInertialNumber(o.target_inertial_number, dmean,
                                                                    rho_eff, o.sigma3);
  if (o.servo.max_speed <= 0) sys.cell().servo.max_speed = res.strain_rate * packing.cell_height;
  const auto t_all = std::chrono::steady_clock::now();
  auto t0 = t_all;

  if (o.layers > 0) {
    // Ribs first, so the grid holds together while the soil settles round it.
    res.grid_bonds = sys.InstallBonds(o.grid_bond_gap_ratio, Group::kGrid, Group::kGrid);
    sys.Refresh();
    const double soil_dt = sys.critical_timestep(Group::kSoil);
    const double grid_dt = sys.critical_timestep(Group::kGrid);
    if (o.grid_mass_scaling && grid_dt < soil_dt) {
      res.grid_mass_scale = 1.05 * (soil_dt / grid_dt) * (soil_dt / grid_dt);
      sys.ScaleMass(Group::kGrid, res.grid_mass_scale);
    }
    // Negative: the model's own law, and no SetModel (the session-4 path).
    if (o.grid_placement_friction >= 0)
      sys.SetModel(PlacementModel(model, o.grid_placement_friction));
    if (!start_radius.empty()) {
      res.soil_shrunk = RefillAroundGrid(sys, start_radius, o.grid_refill_steps, progress);
      res.stages.push_back(
          {"grid-refill", static_cast<uint64_t>(o.grid_refill_steps), Seconds(t0)});
      t0 = std::chrono::steady_clock::now();
    }
    const uint64_t steps = Settle(sys, o.seating_stress, 0.02, o.consolidation_unbalanced,
                                  o.max_consolidation_steps, progress, "grid-settle");
    res.stages.push_back({"grid-settle", steps, Seconds(t0)});
    t0 = std::chrono::steady_clock::now();
    if (o.grid_placement_friction >= 0) sys.SetModel(model);
  }

  // Bonds on the seated soil contacts.
  res.bonds_installed = sys.InstallBonds(o.bond_gap_ratio);
  // Soil-grid pairs whose law has bonds (grid_interface_adhesion gives them
  // one) are bonded on the same rule.
  const int soil = static_cast<int>(Group::kSoil), grid = static_cast<int>(Group::kGrid);
  if (o.layers > 0 && model.pair[soil][grid].bond_modulus > 0)
    res.bonds_installed += sys.InstallBonds(o.bond_gap_ratio, Group::kSoil, Group::kGrid);

  // A test that would take days (a tiny time step, a very slow rate) is
  // refused before it runs, and one of hours is warned of.
  {
    const double loading_steps = o.axial_strain / (res.strain_rate * sys.timestep());
    const double work = loading_steps * static_cast<double>(res.particles);
    const int threads = std::max(1, o.system.threads);
    const double hours = work / (kNominalParticleStepsPerS * threads) / 3600;
    std::ostringstream w;
    w.precision(3);
    w << "the loading takes " << loading_steps << " steps of dt = " << sys.timestep()
      << " s (strain " << o.axial_strain << " at " << res.strain_rate << " 1/s) for "
      << res.particles << " particles: " << work << " particle-steps, about " << hours << " h on "
      << threads << " thread(s) at " << kNominalParticleStepsPerS << " particle-steps/s each";
    if (o.max_particle_steps > 0 && work > o.max_particle_steps) {
      w << ", over the limit of " << o.max_particle_steps
        << " particle-steps; raise the time step (--timestep, --mass-scale), the rate (--rate, "
           "--inertial-number) or the limit (--max-particle-steps; 0 = none)";
      throw std::invalid_argument(w.str());
    }
    if (hours > 1) res.warnings.push_back(w.str());
  }

  // Isotropic consolidation.
  const uint64_t steps_consolidation =
      Settle(sys, o.sigma3, o.consolidation_tolerance, o.consolidation_unbalanced,
             o.max_consolidation_steps, progress, "consolidate");
  (void)steps_consolidation;
  res.stages.push_back({"consolidate", steps_consolidation, Seconds(t0)});
  if (o.layers > 0) {
    res.grid_height_consolidated = GridHeights(sys, layer_of_tag, o.layers);
    for (int l = 1; l <= o.layers; ++l)
      res.grid_height_nominal.push_back(double(l) / (o.layers + 1));
  }

  // Axial loading: platens at constant speed, side wall holds sigma3.
  const auto t1 = std::chrono::steady_clock::now();
  const uint64_t steps_before = sys.step_count();
  CylinderCell& c = sys.cell();
  const double h0 = c.Height(), v0 = c.Volume(), r0 = c.Radius();
  // Boundary effects (effects/loading_boundary.h): the side wall holds
  // sigma3 plus their radial stresses, and each records its quantities.
  const bool boundary_effects = model.HasBoundaryEffects();
  auto boundary_state = [&]() { return LoadingBoundaryState{r0, c.Radius(), v0, c.Volume()}; };
  auto side_target = [&]() {
    const LoadingBoundaryState s = boundary_state();
    double target = o.sigma3;
    ForEachBoundaryEffect([&](auto e) {
      using E = decltype(e);
      E::AddSideStress(BoundaryCoeffs<E>(model), s, target);
    });
    return std::max(0.0, target);
  };
  res.specimen_height = h0;
  res.specimen_z_bottom = c.bottom.position;
  res.specimen_diameter = 2 * c.Radius();
  res.porosity_consolidated = 1 - vsolid / v0;
  const double predicted_i = res.strain_rate * dmean / std::sqrt(o.sigma3 / rho_eff);
  if (predicted_i > 1e-3) {
    std::ostringstream w;
    w << "the loading rate " << res.strain_rate << " 1/s gives an inertial number of "
      << predicted_i << " at sigma3, above the quasi-static limit 1e-3; lower --rate";
    res.warnings.push_back(w.str());
  }
  const double vplaten = 0.5 * res.strain_rate * h0;
  c.bottom.mode = WallMode::kVelocity;
  c.top.mode = WallMode::kVelocity;
  c.servo.max_speed = std::max(c.servo.max_speed, 4 * vplaten);
  const double duration = o.axial_strain / res.strain_rate;
  const uint64_t est_steps = static_cast<uint64_t>(duration / sys.timestep()) + 1;
  const uint64_t every = std::max<uint64_t>(1, est_steps / o.record_points);
  std::vector<double> snaps = o.snapshot_strains;
  std::sort(snaps.begin(), snaps.end());
  size_t next_snap = 0;
  const double t_start = sys.time();
  // Platen speed at loading time t, rising linearly over T (0: full speed at
  // once; the strain reached at T is rate * T / 2). False once at full speed,
  // so the time-step loop stops calling it.
  const double ramp_time = 2 * o.loading_ramp_strain / res.strain_rate;
  res.loading_ramp_strain = o.loading_ramp_strain;
  auto set_platen_speed = [&](double t) {
    const double v = t < ramp_time ? vplaten * (t / ramp_time) : vplaten;
    c.bottom.velocity = v;
    c.top.velocity = -v;
    return t < ramp_time;
  };
  bool ramping = set_platen_speed(0.0);
  const EnergyLedger ledger0 = sys.energy();
  if (o.system.track_energy) res.loading_energy.start = sys.Stored();
  auto record = [&](double strain) {
    CurvePoint pt;
    pt.axial_strain = strain;
    pt.axial_stress = c.AxialStress();
    pt.confining_stress = c.RadialStress();
    pt.deviator_stress = pt.axial_stress - pt.confining_stress;
    if (boundary_effects) {
      const LoadingBoundaryState s = boundary_state();
      ForEachBoundaryEffect([&](auto e) {
        using E = decltype(e);
        E::Record(BoundaryCoeffs<E>(model), s, pt);
      });
    }
    pt.volumetric_strain = (v0 - c.Volume()) / v0;
    const ContactCounts cc = sys.CountContacts();
    pt.coordination_number = 2.0 * cc.soil_active / res.soil_particles;
    if (o.layers > 0) {
      const GridTensionSample g = MeasureGridTension(sys, layer_of_tag, o.layers, o.grid.aperture);
      pt.layer_max_tension = g.max;
      pt.layer_mean_tension = g.mean;
      pt.layer_broken_bonds = g.broken;
      for (int l = 0; l < o.layers; ++l) {
        pt.grid_max_tension = l == 0 ? g.max[l] : std::max(pt.grid_max_tension, g.max[l]);
        pt.grid_mean_tension += g.mean[l] / o.layers;
      }
      res.peak_grid_tension = std::max(res.peak_grid_tension, pt.grid_max_tension);
    }
    pt.intact_bonds = cc.bonded;
    pt.broken_bonds = sys.bond_breaks().size();
    pt.porosity = 1 - vsolid / c.Volume();
    const double p = (pt.axial_stress + 2 * pt.confining_stress) / 3;
    pt.inertial_number = p > 0 ? res.strain_rate * dmean / std::sqrt(p / rho_eff) : 0;
    pt.time = sys.time() - t_start;
    pt.step = sys.step_count();
    res.max_inertial_number = std::max(res.max_inertial_number, pt.inertial_number);
    if (!o.measuring_spheres.empty())
      for (const MeasuringSample& m : MeasureSpheres(sys, o.measuring_spheres)) {
        pt.sphere_porosity.push_back(m.porosity);
        pt.sphere_coordination.push_back(m.coordination);
        pt.sphere_particles.push_back(m.particles);
      }
    res.curve.push_back(pt);
  };
  record(0.0);
  while (next_snap < snaps.size() && snaps[next_snap] <= 0.0)
    res.snapshots.push_back(TakeSnapshot(sys, 0.0)), ++next_snap;
  uint64_t k = 0;
  double strain = 0;
  while (strain < o.axial_strain) {
    if (boundary_effects) c.side.target_stress = side_target();
    if (ramping) ramping = set_platen_speed(sys.time() - t_start);
    sys.Step();
    ++k;
    strain = (h0 - c.Height()) / h0;
    const bool snap = next_snap < snaps.size() && strain >= snaps[next_snap];
    if (k % every == 0 || strain >= o.axial_strain || snap) record(strain);
    while (next_snap < snaps.size() && strain >= snaps[next_snap]) {
      res.snapshots.push_back(TakeSnapshot(sys, strain));
      ++next_snap;
    }
    if (progress && k % 2000 == 0) {
      std::ostringstream d;
      d << "strain " << 100 * strain << "%, q " << res.curve.back().deviator_stress / 1e3 << " kPa";
      progress({"shear", strain / o.axial_strain, d.str()});
    }
  }
  if (o.system.track_energy) {
    res.loading_energy.ledger = sys.energy() - ledger0;
    res.loading_energy.end = sys.Stored();
  }
  res.loading_steps = sys.step_count() - steps_before;
  res.stages.push_back({"shear", res.loading_steps, Seconds(t1)});
  res.timestep = sys.timestep();
  res.steps = sys.step_count();
  res.wall_time_s = Seconds(t_all);
  res.particle_steps_per_s = res.particles * static_cast<double>(res.steps) / res.wall_time_s;
  for (const CurvePoint& pt : res.curve)
    if (pt.deviator_stress > res.peak_deviator) {
      res.peak_deviator = pt.deviator_stress;
      res.axial_strain_at_peak = pt.axial_strain;
    }
  const ContactCounts cc = sys.CountContacts();
  res.contacts_per_particle = 2.0 * cc.soil_active / res.soil_particles;
  if (o.layers > 0) res.grid_height_final = GridHeights(sys, layer_of_tag, o.layers);
  res.listed_pairs_per_particle = static_cast<double>(sys.pairs().pairs()) / res.particles;
  res.neighbor_builds = sys.neighbor_builds();
  res.breaks = sys.bond_breaks();
  return res;
}

}  // namespace demcal
