#include "triaxial_test.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <sstream>

namespace demcal {

namespace {
double Seconds(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

double MeanDiameter(const ParticleData& p) {
  double s = 0;
  for (double r : p.radius) s += 2 * r;
  return s / p.size();
}

double SolidVolume(const ParticleData& p) {
  double v = 0;
  for (double r : p.radius) v += 4.0 / 3.0 * M_PI * r * r * r;
  return v;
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
  else if (!(density > 0))
    s << "density must be positive";
  else if (!(bond_gap_ratio >= 0))
    s << "bond gap ratio must be >= 0";
  else if (record_points < 2)
    s << "record_points must be at least 2";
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

CylinderCell CellFromPacking(const Packing& packing) {
  CylinderCell c;
  c.bottom.position = packing.z_bottom;
  c.top.position = packing.z_bottom + packing.cell_height;
  c.side.position = packing.cell_radius;
  return c;
}

double StrainRateForInertialNumber(double target, double mean_diameter,
                                   double density, double sigma3) {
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
  DemSystem sys(ParticlesFromPacking(packing, o.density), model, cell, o.system);
  const double rho_eff = o.density * o.system.mass_scale;
  const double dmean = MeanDiameter(sys.particles());
  const double vsolid = SolidVolume(sys.particles());
  res.particles = sys.particles().size();

  // Bonds on the seated contacts.
  res.bonds_installed = sys.InstallBonds(o.bond_gap_ratio);
  res.strain_rate = o.strain_rate > 0
                        ? o.strain_rate
                        : StrainRateForInertialNumber(o.target_inertial_number, dmean,
                                                      rho_eff, o.sigma3);
  if (o.servo.max_speed <= 0) sys.cell().servo.max_speed = res.strain_rate * packing.cell_height;

  // Isotropic consolidation.
  auto t0 = std::chrono::steady_clock::now();
  for (Wall* w : {&sys.cell().bottom, &sys.cell().top, &sys.cell().side}) {
    w->mode = WallMode::kServo;
    w->target_stress = o.sigma3;
  }
  uint64_t s = 0;
  for (; s < o.max_consolidation_steps; ++s) {
    sys.Step();
    if (s % 100 == 99) {
      const CylinderCell& c = sys.cell();
      const double ea = std::fabs(c.AxialStress() / o.sigma3 - 1);
      const double er = std::fabs(c.RadialStress() / o.sigma3 - 1);
      const double ub = sys.UnbalancedForceRatio();
      if (progress && s % 2000 == 1999) {
        std::ostringstream d;
        d << "axial " << c.AxialStress() / 1e3 << " kPa, radial " << c.RadialStress() / 1e3
          << " kPa, unbalanced " << ub;
        progress({"consolidate", std::min(1.0, s / 30000.0), d.str()});
      }
      if (ea < o.consolidation_tolerance && er < o.consolidation_tolerance &&
          ub < o.consolidation_unbalanced)
        break;
    }
  }
  if (s >= o.max_consolidation_steps)
    throw SimulationError("consolidation did not reach sigma3 = " +
                          std::to_string(o.sigma3 / 1e3) + " kPa within " +
                          std::to_string(o.max_consolidation_steps) +
                          " steps; check the moduli or raise the step limit");
  res.stages.push_back({"consolidate", sys.step_count(), Seconds(t0)});

  // Axial loading: platens at constant speed, side wall holds sigma3.
  const auto t1 = std::chrono::steady_clock::now();
  const uint64_t steps_before = sys.step_count();
  CylinderCell& c = sys.cell();
  const double h0 = c.Height(), v0 = c.Volume();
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
  c.bottom.velocity = vplaten;
  c.top.mode = WallMode::kVelocity;
  c.top.velocity = -vplaten;
  c.servo.max_speed = std::max(c.servo.max_speed, 4 * vplaten);
  const double duration = o.axial_strain / res.strain_rate;
  const uint64_t est_steps = static_cast<uint64_t>(duration / sys.timestep()) + 1;
  const uint64_t every = std::max<uint64_t>(1, est_steps / o.record_points);
  std::vector<double> snaps = o.snapshot_strains;
  std::sort(snaps.begin(), snaps.end());
  size_t next_snap = 0;
  const double t_start = sys.time();
  auto record = [&](double strain) {
    CurvePoint pt;
    pt.axial_strain = strain;
    pt.axial_stress = c.AxialStress();
    pt.confining_stress = c.RadialStress();
    pt.deviator_stress = pt.axial_stress - pt.confining_stress;
    pt.volumetric_strain = (v0 - c.Volume()) / v0;
    const ContactCounts cc = sys.CountContacts();
    pt.coordination_number = 2.0 * cc.soil_active / res.particles;
    pt.intact_bonds = cc.bonded;
    pt.broken_bonds = sys.bond_breaks().size();
    pt.porosity = 1 - vsolid / c.Volume();
    const double p = (pt.axial_stress + 2 * pt.confining_stress) / 3;
    pt.inertial_number = p > 0 ? res.strain_rate * dmean / std::sqrt(p / rho_eff) : 0;
    pt.time = sys.time() - t_start;
    pt.step = sys.step_count();
    res.max_inertial_number = std::max(res.max_inertial_number, pt.inertial_number);
    res.curve.push_back(pt);
  };
  record(0.0);
  while (next_snap < snaps.size() && snaps[next_snap] <= 0.0)
    res.snapshots.push_back(TakeSnapshot(sys, 0.0)), ++next_snap;
  uint64_t k = 0;
  double strain = 0;
  while (strain < o.axial_strain) {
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
      d << "strain " << 100 * strain << "%, q " << res.curve.back().deviator_stress / 1e3
        << " kPa";
      progress({"shear", strain / o.axial_strain, d.str()});
    }
  }
  res.loading_steps = sys.step_count() - steps_before;
  res.stages.push_back({"shear", res.loading_steps, Seconds(t1)});
  res.timestep = sys.timestep();
  res.steps = sys.step_count();
  res.wall_time_s = Seconds(t0);
  res.particle_steps_per_s = res.particles * static_cast<double>(res.steps) / res.wall_time_s;
  for (const CurvePoint& pt : res.curve)
    if (pt.deviator_stress > res.peak_deviator) {
      res.peak_deviator = pt.deviator_stress;
      res.axial_strain_at_peak = pt.axial_strain;
    }
  const ContactCounts cc = sys.CountContacts();
  res.contacts_per_particle = 2.0 * cc.active / res.particles;
  res.listed_pairs_per_particle = static_cast<double>(sys.pairs().pairs()) / res.particles;
  res.neighbor_builds = sys.neighbor_builds();
  res.breaks = sys.bond_breaks();
  return res;
}

}  // namespace demcal
