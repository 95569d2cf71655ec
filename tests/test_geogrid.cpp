// Geogrid: geometry, tensile stiffness and strength, and the reinforced
// specimen.
#include <catch2/catch.hpp>
#include <cmath>
#include <cstring>
#include <set>

#include "kernel/effects/effect.h"
#include "kernel/effects/grid_interface_adhesion.h"
#include "kernel/geogrid.h"
#include "kernel/linear_contact.h"
#include "kernel/specimen.h"
#include "kernel/tensile_protocol.h"
#include "kernel/triaxial_protocol.h"
#include "test_helpers.h"

using namespace demcal;
using demcal::testing::FarWalls;
using demcal::testing::IndexOf;

TEST_CASE("grid layer geometry: aperture, ribs, disc, bonds", "[geogrid]") {
  GeogridOptions o;
  const double disc = 0.5 * 61.8e-3 - o.edge_clearance;  // 28.9 mm
  const GeogridLayer g = BuildGeogridLayer(o, disc);
  // Ribs through the centre and at +-20 mm in x and in y.
  CHECK(g.ribs == 6);
  std::set<long> rib_y;  // y of particles on x-ribs, in 0.1 mm units
  double rmax = 0;
  for (size_t i = 0; i < g.x.size(); ++i) {
    rmax = std::max(rmax, std::hypot(g.x[i], g.y[i]));
    // Every particle sits on a rib line: x or y a multiple of the aperture.
    const double fx = std::fabs(g.x[i] / o.aperture - std::round(g.x[i] / o.aperture));
    const double fy = std::fabs(g.y[i] / o.aperture - std::round(g.y[i] / o.aperture));
    CHECK(std::min(fx, fy) < 1e-9);
    if (fy < 1e-9) rib_y.insert(std::lround(g.y[i] * 1e4));
  }
  CHECK(rib_y == std::set<long>{-200, 0, 200});
  CHECK(rmax + o.particle_radius <= disc + 1e-12);
  CHECK(rmax + o.particle_radius > disc - 2 * o.particle_radius);  // the disc is filled
  // Bonds join touching neighbours along ribs only.
  for (const auto& [a, b] : g.bonds)
    CHECK(std::hypot(g.x[a] - g.x[b], g.y[a] - g.y[b]) == Approx(2 * o.particle_radius));
  // No particle twice (junctions are shared).
  std::set<std::pair<long, long>> sites;
  for (size_t i = 0; i < g.x.size(); ++i)
    sites.insert({std::lround(g.x[i] * 1e6), std::lround(g.y[i] * 1e6)});
  CHECK(sites.size() == g.x.size());
  // A rib of m particles has m - 1 bonds; junction particles belong to two
  // ribs: bonds = particles + junctions - ribs.
  size_t junctions = 0;
  for (size_t i = 0; i < g.x.size(); ++i) {
    const double fx = std::fabs(g.x[i] / o.aperture - std::round(g.x[i] / o.aperture));
    const double fy = std::fabs(g.y[i] / o.aperture - std::round(g.y[i] / o.aperture));
    if (fx < 1e-9 && fy < 1e-9) ++junctions;
  }
  // The centre and (0, +-20), (+-20, 0) mm; the disc cuts off the corners.
  CHECK(junctions == 5);
  CHECK(g.bonds.size() == g.x.size() + junctions - g.ribs);
}

TEST_CASE("layers sit at equal spacing", "[geogrid]") {
  CHECK(GeogridLayerHeights(1, 0, 0.12) == std::vector<double>{0.06});
  const auto h2 = GeogridLayerHeights(2, 0.01, 0.12);
  CHECK(h2[0] == Approx(0.05));
  CHECK(h2[1] == Approx(0.09));
  const auto h3 = GeogridLayerHeights(3, 0, 0.12);
  CHECK(h3[0] == Approx(0.03));
  CHECK(h3[1] == Approx(0.06));
  CHECK(h3[2] == Approx(0.09));
  GeogridOptions bad;
  bad.aperture = 21e-3;  // not a multiple of the 2 mm particle diameter
  CHECK_FALSE(bad.IsValid(nullptr));
}

namespace {
// A 3-rib, 6-aperture strip of ribs of spheres of `rib_radius`, pulled to
// failure; checks the chain's elastic slope (bonds in series: T/w = E-bar
// A-bar eps / aperture, at 5% strain) and the 50 kN/m at 13% target.
TensileResult CheckedStrip(const MicroParameters& g, double rib_radius) {
  TensileOptions o;
  o.grid.particle_radius = rib_radius;
  o.ribs = 3;
  o.apertures = 6;
  o.system.threads = 2;
  REQUIRE(o.IsValid(nullptr));
  const TensileResult r = RunTensileTest(g, o);
  const double area = M_PI * rib_radius * rib_radius;
  const double slope = g.bond_effective_modulus * area / o.grid.aperture;  // N/m per strain
  const TensilePoint* p = nullptr;
  for (const auto& q : r.curve)
    if (q.strain >= 0.05) {
      p = &q;
      break;
    }
  REQUIRE(p != nullptr);
  CHECK(p->tension_kn_per_m * 1e3 / p->strain == Approx(slope).epsilon(0.01));
  // Failure where the rib force reaches sigma_c A.
  CHECK(r.ultimate_tension_kn_per_m ==
        Approx(g.bond_tensile_strength * area / o.grid.aperture / 1e3).epsilon(0.02));
  CHECK(r.ultimate_tension_kn_per_m == Approx(50).margin(2.5));
  CHECK(r.strain_at_ultimate == Approx(0.13).margin(0.02));
  return r;
}
}  // namespace

TEST_CASE("tensile strip: elastic slope of the rib chains and failure at the bond strength",
          "[geogrid][tensile]") {
  const TensileResult r = CheckedStrip(DefaultGeogridParameters(), 1e-3);
  CHECK(!r.breaks.empty());
  CHECK(r.breaks[0].mode == BondFailure::kTensile);
  CHECK(r.curve.back().tension_kn_per_m < 0.2 * r.ultimate_tension_kn_per_m);
}

TEST_CASE("wider ribs: the default bonds scale as 1 / R^2 and the strip keeps 50 kN/m at 13%",
          "[geogrid][tensile]") {
  // Ribs of 2 mm spheres (4 mm wide, 5 per aperture): the bond area is 4x,
  // so sigma-bar_c and E-bar fall 4x for the same rib force and stiffness.
  const MicroParameters g1 = DefaultGeogridParameters();
  const MicroParameters g2 = DefaultGeogridParameters(2e-3);
  CHECK(g2.bond_tensile_strength == Approx(g1.bond_tensile_strength / 4).epsilon(1e-12));
  CHECK(g2.bond_effective_modulus == Approx(g1.bond_effective_modulus / 4).epsilon(1e-12));
  CHECK(g2.bond_cohesion == Approx(g1.bond_cohesion / 4).epsilon(1e-12));
  CheckedStrip(g2, 2e-3);
  // A radius the aperture is no whole multiple of is refused, by name.
  GeogridOptions bad;
  bad.particle_radius = 1.5e-3;
  std::string err;
  CHECK(!bad.IsValid(&err));
  CHECK(err.find("whole multiple") != std::string::npos);
}

TEST_CASE("flexible ribs (bond_bending_factor 0.01) keep the strip's 50 kN/m at 13%",
          "[geogrid][tensile]") {
  // A straight strip in tension does not bend: the factor leaves the
  // geogrid stage's target where it was. Ribs of 2 mm spheres: the strip of
  // 1 mm ones takes a minute per run.
  MicroParameters g = DefaultGeogridParameters(2e-3);
  const TensileResult stiff = CheckedStrip(g, 2e-3);
  g.bond_bending_factor = 0.01;
  const TensileResult flexible = CheckedStrip(g, 2e-3);
  CHECK(flexible.ultimate_tension_kn_per_m ==
        Approx(stiff.ultimate_tension_kn_per_m).epsilon(0.01));
  CHECK(flexible.strain_at_ultimate == Approx(stiff.strain_at_ultimate).epsilon(0.02));
}

namespace {
const Packing& Scale3Packing() {
  static const Packing p = [] {
    PackingOptions o;
    o.geometry.scale = 3;
    o.seed = 5;
    o.threads = 2;
    return GeneratePacking(o);
  }();
  return p;
}
}  // namespace

TEST_CASE("a reinforced specimen keeps its grid in place through consolidation", "[geogrid]") {
  TriaxialOptions o;
  o.layers = 2;
  o.axial_strain = 0.01;
  o.snapshot_strains = {};
  o.system.threads = 2;
  const PhysicsModel m = ReinforcedModel(MicroParameters{}, DefaultGeogridParameters(), 0.5);
  const TriaxialResult r = RunTriaxial(Scale3Packing(), m, o);
  REQUIRE(r.grid_height_consolidated.size() == 2);
  for (int l = 0; l < 2; ++l) {
    CHECK(r.grid_height_consolidated[l] == Approx(r.grid_height_nominal[l]).margin(0.02));
    CHECK(r.grid_height_final[l] == Approx(r.grid_height_nominal[l]).margin(0.02));
  }
  for (const CurvePoint& p : r.curve)
    for (size_t b : p.layer_broken_bonds) CHECK(b == 0);
  CHECK(r.grid_particles > 0);
  CHECK(r.soil_removed > 0);
  // Each layer: bonds = particles + junctions - ribs (see the geometry test).
  const GeogridLayer one = BuildGeogridLayer(GeogridOptions{}, Scale3Packing().cell_radius - 2e-3);
  CHECK(r.grid_particles == 2 * one.x.size());
  CHECK(r.grid_bonds == 2 * one.bonds.size());
  // Plain and reinforced specimens share the soil packing elsewhere.
  CHECK(r.soil_particles + r.soil_removed == Scale3Packing().size());
}

TEST_CASE("the grid refill keeps the soil round the ribs as dense as the plain specimen",
          "[geogrid][slow]") {
  // Removing every soil particle a rib overlaps takes ~12% of the soil out
  // of a scale-3 specimen with 3 layers and leaves loose layers round the
  // grid; shrinking them to clear the ribs and regrowing them keeps them.
  TriaxialOptions o;
  o.layers = 3;
  o.axial_strain = 0.002;
  o.snapshot_strains = {0.0};
  o.system.threads = 2;
  o.sigma3 = 50e3;
  // A stiff clay (the default calibration's), which keeps the voids the
  // removal rule leaves; a soft one closes them in consolidation.
  MicroParameters clay;
  clay.friction = 1.48;
  clay.effective_modulus = 1.05e8;
  clay.bond_effective_modulus = 1.09e5;
  clay.bond_tensile_strength = 2.7e5;
  clay.bond_cohesion = 3.8e3;
  const PhysicsModel m = ReinforcedModel(clay, DefaultGeogridParameters(), 0.5);
  const Packing& packing = Scale3Packing();
  TriaxialOptions removal = o;
  removal.grid_refill_steps = 0;
  removal.grid_placement_friction = -1;  // the session-4 rules: the clay's friction
  TriaxialOptions own_friction = o;
  own_friction.grid_placement_friction = -1;
  const TriaxialResult arched = RunTriaxial(packing, m, own_friction);
  const TriaxialResult old_rule = RunTriaxial(packing, m, removal);
  const TriaxialResult refill = RunTriaxial(packing, m, o);
  TriaxialOptions plain_o = o;
  plain_o.layers = 0;
  const TriaxialResult plain = RunTriaxial(packing, m, plain_o);
  CHECK(old_rule.soil_shrunk == 0);
  CHECK(refill.soil_shrunk > 0);
  CHECK(refill.soil_removed + refill.soil_shrunk == old_rule.soil_removed);
  CHECK(refill.soil_removed < 0.2 * old_rule.soil_removed);
  // Every kept particle is back at its packing radius.
  REQUIRE(refill.snapshots.size() == 1);
  const ParticleSnapshot& s = refill.snapshots[0];
  std::vector<double> radius_of_tag(s.tag.size());
  for (size_t i = 0; i < s.tag.size(); ++i) radius_of_tag[s.tag[i]] = s.radius[i];
  std::vector<int8_t> layer_of_tag;
  size_t removed = 0;
  std::vector<double> start;
  const ParticleData p = ReinforcedParticles(packing, o.density, o.layers, o.grid, o.grid_density,
                                             &layer_of_tag, &removed, &start, 0.1);
  REQUIRE(p.size() == s.tag.size());
  double worst = 0;
  for (size_t t = 0; t < p.size(); ++t)
    worst = std::max(worst, std::fabs(radius_of_tag[t] - p.radius[t]) / p.radius[t]);
  CHECK(worst < 1e-12);
  // Consolidated porosity (soil + grid solids): the refill is closer to the
  // plain specimen's than the removal rule is.
  CHECK(refill.porosity_consolidated < old_rule.porosity_consolidated - 0.01);
  CAPTURE(plain.porosity_consolidated, refill.porosity_consolidated, arched.porosity_consolidated,
          old_rule.porosity_consolidated);
  CHECK(std::fabs(refill.porosity_consolidated - plain.porosity_consolidated) <
        0.5 * std::fabs(old_rule.porosity_consolidated - plain.porosity_consolidated));
  // Placed at the packing's friction (the default) the soil round the grid is
  // as dense as the plain specimen (measured 0.4484 against 0.4472); regrown
  // at the clay's friction of 1.48 it arches and stays looser (0.4616).
  CHECK(std::fabs(refill.porosity_consolidated - plain.porosity_consolidated) < 0.005);
  CHECK(arched.porosity_consolidated > plain.porosity_consolidated + 0.01);
}

TEST_CASE("grid tensions stay at zero in an unloaded specimen", "[geogrid]") {
  // Only the grid, inside fixed walls that it does not touch: nothing loads it.
  Packing empty;
  empty.x = {0.0};
  empty.y = {0.0};
  empty.z = {0.005};
  empty.radius = {1e-3};
  empty.cell_height = 0.12;
  empty.cell_radius = 0.0309;
  std::vector<int8_t> layer_of_tag;
  size_t removed = 0;
  ParticleData p =
      ReinforcedParticles(empty, 2650, 1, GeogridOptions{}, 800, &layer_of_tag, &removed);
  CylinderCell c = CellFromPacking(empty);
  DemSystem s(std::move(p), ReinforcedModel(MicroParameters{}, DefaultGeogridParameters(), 0.5), c,
              SystemOptions{});
  REQUIRE(s.InstallBonds(0.05, Group::kGrid, Group::kGrid) > 0);
  s.Run(2000);
  double worst = 0;
  for (size_t k = 0; k < s.pairs().pairs(); ++k)
    if (s.pairs().flags[k] & kBonded)
      worst = std::max(worst, std::fabs(s.pairs().state[k].bond.fn));
  // Zero up to round-off of the lattice positions (the rib force at failure
  // is 1 kN).
  CHECK(worst < 1e-9);
}

TEST_CASE("grid_interface_adhesion: a soil-grid bond breaks at ratio x sigma_c, neutral adds none",
          "[geogrid][effects]") {
  MicroParameters clay;
  clay.bond_effective_modulus = 1e6;
  clay.bond_tensile_strength = 2e4;
  clay.bond_cohesion = 1e12;  // tension decides
  clay.damping = 0;
  MicroParameters grid = DefaultGeogridParameters();
  grid.effective_modulus = 1e6;  // so the 1 us step is stable for the pair
  const PhysicsModel base = ReinforcedModel(clay, grid, 0.5);
  PhysicsModel neutral = base;
  ApplyEffects({{"grid_interface_adhesion", {}}}, neutral);
  CHECK(!GridInterfaceBonded(neutral));
  CHECK(std::memcmp(&neutral.pair, &base.pair, sizeof(base.pair)) == 0);
  PhysicsModel glued = base;
  ApplyEffects({{"grid_interface_adhesion", {{"strength_ratio", 2.0}}}}, glued);
  REQUIRE(GridInterfaceBonded(glued));
  // A soil sphere and a grid sphere 1 nm apart, bonded; the grid one pulled
  // away at v. Returns the step at which the bond broke (-1: not within
  // max_steps) and the failure mode.
  const double r = 1e-3, dt = 1e-6, v = 1e-3;
  CylinderCell far;
  far.bottom.position = -1;
  far.top.position = 1;
  far.side.position = 1;
  SystemOptions so;
  so.timestep = dt;
  auto pull_apart = [&](const PhysicsModel& model, int max_steps, BondFailure* mode) {
    ParticleData p;
    p.Add(0, 0, 0, r, 2650);
    p.Add(2 * r + 1e-9, 0, 0, r, 800);
    p.group[1] = static_cast<uint8_t>(Group::kGrid);
    p.fixed[0] = p.fixed[1] = 1;
    DemSystem sys(std::move(p), model, far, so);
    CHECK(sys.InstallBonds(0.01, Group::kSoil, Group::kSoil) == 0);
    REQUIRE(sys.InstallBonds(0.01, Group::kSoil, Group::kGrid) == 1);
    for (size_t i = 0; i < 2; ++i)
      if (sys.particles().tag[i] == 1) sys.particles().vx[i] = v;
    for (int k = 1; k <= max_steps; ++k) {
      sys.Step();
      if (!sys.bond_breaks().empty()) {
        *mode = sys.bond_breaks()[0].mode;
        return k;
      }
    }
    return -1;
  };
  // kn-bar = E-bar* / (R1 + R2); failure at sigma = 2 sigma_c.
  const double knb = clay.bond_effective_modulus / (2 * r);
  const int expected = static_cast<int>(std::ceil(2 * clay.bond_tensile_strength / knb / (v * dt)));
  BondFailure mode = BondFailure::kNone;
  const int broke = pull_apart(glued, 2 * expected, &mode);
  REQUIRE(broke > 0);
  CHECK(std::abs(broke - expected) <= 1);
  CHECK(mode == BondFailure::kTensile);
  // Its own modulus: four times stiffer, the same strength, a quarter of the
  // stretch at failure.
  PhysicsModel stiff = base;
  ApplyEffects({{"grid_interface_adhesion",
                 {{"strength_ratio", 2.0}, {"bond_modulus", 4 * clay.bond_effective_modulus}}}},
               stiff);
  const int s = static_cast<int>(Group::kSoil), g = static_cast<int>(Group::kGrid);
  CHECK(stiff.pair[s][g].bond_modulus == 4 * clay.bond_effective_modulus);
  CHECK(stiff.pair[g][s].bond_modulus == 4 * clay.bond_effective_modulus);
  CHECK(stiff.pair[s][s].bond_modulus == base.pair[s][s].bond_modulus);
  CHECK(stiff.pair[s][g].strength.tensile == glued.pair[s][g].strength.tensile);
  const int expected4 =
      static_cast<int>(std::ceil(2 * clay.bond_tensile_strength / (knb * 4) / (v * dt)));
  mode = BondFailure::kNone;
  const int broke4 = pull_apart(stiff, 2 * expected4, &mode);
  REQUIRE(broke4 > 0);
  CHECK(std::abs(broke4 - expected4) <= 1);
  CHECK(mode == BondFailure::kTensile);
}

TEST_CASE(
    "grid_interface_suction: a soil and a grid sphere attract with s pi min(R)^2, soil "
    "pairs keep their own suction, neutral changes nothing",
    "[geogrid][effects]") {
  MicroParameters clay;
  clay.effective_modulus = 1e6;
  clay.damping = 0;
  MicroParameters grid = DefaultGeogridParameters();
  const PhysicsModel base = ReinforcedModel(clay, grid, 0.5);
  PhysicsModel neutral = base;
  ApplyEffects({{"grid_interface_suction", {}}}, neutral);
  CHECK(std::memcmp(&neutral.pair, &base.pair, sizeof(base.pair)) == 0);
  CHECK(!neutral.ActsAtDistance());
  const double s = 4e4, rs = 1e-3, rg = 0.5e-3;  // the grid sphere is the smaller
  PhysicsModel wet = base;
  ApplyEffects({{"grid_interface_suction", {{"suction", s}}}}, wet);
  const int S = static_cast<int>(Group::kSoil), G = static_cast<int>(Group::kGrid);
  // Soil-soil menisci are suction_cohesion's; none between grid particles.
  CHECK(Coeffs<GridInterfaceSuction>(wet.pair[S][S]).suction == 0.0);
  CHECK(Coeffs<GridInterfaceSuction>(wet.pair[G][G]).suction == 0.0);
  CHECK(Coeffs<GridInterfaceSuction>(wet.pair[S][G]).suction == s);
  CHECK(wet.ActsAtDistance());
  // Force on the soil sphere (at x = 0) from a grid sphere at surface gap
  // `gap` along +x; `grid_second` false makes the second sphere soil too.
  auto force_on_soil = [&](const PhysicsModel& model, double gap, bool grid_second = true) {
    ParticleData p;
    p.Add(0, 0, 0, rs, 2650);
    p.Add(rs + rg + gap, 0, 0, rg, 800);
    if (grid_second) p.group[1] = static_cast<uint8_t>(Group::kGrid);
    p.fixed[0] = p.fixed[1] = 1;
    SystemOptions o;
    o.timestep = 1e-7;
    DemSystem sys(std::move(p), model, FarWalls(), o);
    sys.Step();
    return sys.particles().fx[IndexOf(sys, 0)];
  };
  const double fcap = s * M_PI * rg * rg;                // min(R) is the grid sphere's
  CHECK(force_on_soil(wet, 0.02 * rg) == Approx(fcap));  // towards the grid
  CHECK(force_on_soil(wet, 0.049 * rg) == Approx(fcap));
  CHECK(force_on_soil(wet, 0.08 * rg) == 0.0);         // meniscus broken
  CHECK(force_on_soil(wet, 0.02 * rg, false) == 0.0);  // soil-soil: dry
  CHECK(force_on_soil(base, 0.02 * rg) == 0.0);        // neutral: none
  const double overlap = 1e-7;                         // touching: the clay's spring minus the pull
  CHECK(force_on_soil(wet, -overlap) ==
        Approx(-LinearNormalStiffness(rs, rg, clay.effective_modulus) * overlap + fcap));
}
