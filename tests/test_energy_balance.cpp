// The energy ledger (kernel/energy_ledger.h): each dissipation term on two
// particles against its closed form, and the balance of a bonded,
// reinforced specimen with every effect on.
#include <catch2/catch.hpp>
#include <cmath>
#include <cstring>

#include "kernel/effects/effect.h"
#include "kernel/effects/suction_cohesion.h"
#include "kernel/geogrid.h"
#include "kernel/linear_contact.h"
#include "kernel/specimen.h"
#include "kernel/triaxial_protocol.h"
#include "test_helpers.h"

using namespace demcal;
using namespace demcal::testing;

namespace {
constexpr double kR = 1e-3;

SystemOptions Tracked(double dt) {
  SystemOptions o;
  o.timestep = dt;
  o.track_energy = true;
  return o;
}

// Two spheres overlapping by `overlap`, both of prescribed velocity; the
// second spins about z at w, so the contact slides without the overlap
// changing.
DemSystem SpinningPair(const PhysicsModel& m, double overlap, double w, double dt) {
  ParticleData p;
  p.Add(0, 0, 0, kR, 2650);
  p.Add(2 * kR - overlap, 0, 0, kR, 2650);
  p.fixed[0] = p.fixed[1] = 1;
  p.wz[1] = w;
  return DemSystem(std::move(p), m, FarWalls(), Tracked(dt));
}
}  // namespace

TEST_CASE("energy ledger: Coulomb slip dissipates mu Fn times the slip, all of the work",
          "[energy]") {
  const MicroParameters mat = Material(1e7, 0.4);
  const PhysicsModel m = SingleMaterialModel(mat);
  const double overlap = 1e-5, w = 1.0, dt = 1e-6;
  DemSystem s = SpinningPair(m, overlap, w, dt);
  const double kn = LinearNormalStiffness(kR, kR, mat.effective_modulus);
  const double ks = kn / mat.stiffness_ratio;
  const int steps = 20000;  // slides 2e-5 m, over three times the elastic 0.4 Fn / ks
  s.Run(steps);
  const double fn = kn * overlap;
  const double arm = kR - 0.5 * overlap;
  const double slip = w * arm * dt * steps - 0.4 * fn / ks;  // once the spring is at the limit
  const EnergyLedger& e = s.energy();
  CHECK(e.contact_slip == Approx(0.4 * fn * slip).epsilon(2e-3));
  // The work the prescribed particles do is the slip plus the spring's store.
  const StoredEnergy st = s.Stored();
  const double spring = 0.5 * (0.4 * fn) * (0.4 * fn) / ks;
  CHECK(st.pair_strain == Approx(0.5 * kn * overlap * overlap + spring).epsilon(1e-9));
  CHECK(e.boundary_work == Approx(e.contact_slip + spring).epsilon(2e-3));
  CHECK(e.local_damping == 0);
  CHECK(e.dashpot == 0);
}

TEST_CASE("energy ledger: rolling slip, dashpot, bond breakage, opened history, suction",
          "[energy]") {
  const double dt = 1e-7;
  SECTION("rolling slip dissipates mu_r R-bar Fn times the relative rotation") {
    MicroParameters mat = Material(1e7, 0.4);
    PhysicsModel m = SingleMaterialModel(mat);
    ApplyEffects({{"rolling_resistance", {{"friction", 0.2}}}}, m);
    const double overlap = 1e-5, w = 1.0;
    ParticleData p;
    p.Add(0, 0, 0, kR, 2650);
    p.Add(2 * kR - overlap, 0, 0, kR, 2650);
    p.fixed[0] = p.fixed[1] = 1;
    p.wz[1] = w;  // rolls about z
    DemSystem s(std::move(p), m, FarWalls(), Tracked(dt));
    const int steps = 200000;  // 0.02 rad
    s.Run(steps);
    const double kn = LinearNormalStiffness(kR, kR, mat.effective_modulus);
    const double kr = kn / mat.stiffness_ratio * 0.25 * kR * kR;
    const double limit = 0.2 * 0.5 * kR * kn * overlap;
    const double theta = w * dt * steps - limit / kr;
    CHECK(s.energy().rolling_slip == Approx(limit * theta).epsilon(2e-3));
  }
  SECTION("a normal dashpot dissipates c vn^2 per unit time") {
    PhysicsModel m = SingleMaterialModel(Material(1e7, 0.4));
    ApplyEffects({{"viscous_damping", {{"critical_ratio", 0.3}}}}, m);
    ParticleData p;
    p.Add(0, 0, 0, kR, 2650);
    p.Add(2 * kR - 1e-5, 0, 0, kR, 2650);
    p.fixed[0] = p.fixed[1] = 1;
    p.vx[1] = -1e-3;  // approaching
    DemSystem s(std::move(p), m, FarWalls(), Tracked(dt));
    s.Run(1000);
    const double kn = LinearNormalStiffness(kR, kR, 1e7);
    const double mass = 2650 * 4.0 / 3 * M_PI * kR * kR * kR;
    const double c = 2 * 0.3 * std::sqrt(0.5 * mass * kn);  // beta 2 sqrt(m* kn)
    CHECK(s.energy().dashpot == Approx(c * 1e-6 * 1000 * dt).epsilon(1e-9));
  }
  SECTION("a breaking bond takes its stored energy; an opening contact its shear spring's") {
    MicroParameters mat = Material(1e7, 0.4);
    mat.bond_effective_modulus = 1e7;
    mat.bond_tensile_strength = 1e5;
    mat.bond_cohesion = 1e5;
    const PhysicsModel m = SingleMaterialModel(mat);
    ParticleData p;
    p.Add(0, 0, 0, kR, 2650);
    p.Add(2 * kR, 0, 0, kR, 2650);
    p.fixed[0] = p.fixed[1] = 1;
    p.vx[1] = 1e-2;  // pulled apart
    DemSystem s(std::move(p), m, FarWalls(), Tracked(dt));
    REQUIRE(s.InstallBonds(0.01) == 1);
    double before = 0;
    for (int k = 0; k < 100000 && s.bond_breaks().empty(); ++k) {
      before = s.Stored().pair_strain;
      s.Step();
    }
    REQUIRE(s.bond_breaks().size() == 1);
    // The bond's energy at the break is the last stored plus one step's work.
    CHECK(s.energy().bond_breakage == Approx(before).epsilon(2e-3));
    CHECK(s.energy().boundary_work == Approx(s.energy().bond_breakage).epsilon(2e-3));
    CHECK(s.Stored().pair_strain == 0);
  }
  SECTION("suction: the work of the meniscus is its potential") {
    PhysicsModel m = SingleMaterialModel(Material(1e7, 0.4));
    ApplyEffects({{"suction_cohesion", {{"suction", 2e4}}}}, m);
    const double reach = kSuctionGapRatio * kR;
    ParticleData p;
    p.Add(0, 0, 0, kR, 2650);
    p.Add(2 * kR + 0.5 * reach, 0, 0, kR, 2650);  // inside the reach, not touching
    p.fixed[0] = p.fixed[1] = 1;
    p.vx[1] = 1e-3;  // drawn apart against the attraction
    DemSystem s(std::move(p), m, FarWalls(), Tracked(dt));
    s.Refresh();  // lists the pair
    const StoredEnergy e0 = s.Stored();
    CHECK(e0.gap_potential == Approx(-2e4 * M_PI * kR * kR * 0.5 * reach).epsilon(1e-12));
    s.Run(200);  // 2e-8 m
    CHECK(s.energy().boundary_work ==
          Approx(s.Stored().gap_potential - e0.gap_potential).epsilon(1e-6));
  }
}

TEST_CASE("the energy balance of a bonded, reinforced specimen with every effect on closes",
          "[energy]") {
  PackingOptions po;
  po.geometry.scale = 4;
  po.seed = 3;
  po.threads = 2;
  const Packing pk = GeneratePacking(po);
  PhysicsModel m = ReinforcedModel(MicroParameters{}, DefaultGeogridParameters(), 0.5);
  std::vector<EffectRequest> all;
  for (const EffectDefinition& e : EffectTable()) {
    EffectRequest r{e.name, {}};
    for (const EffectParameter& q : e.parameters)
      if (q.typical != 0) r.values[q.name] = q.neutral + q.typical;
    all.push_back(r);
  }
  ApplyEffects(all, m);
  TriaxialOptions o;
  o.layers = 1;
  o.axial_strain = 0.08;
  o.snapshot_strains = {};
  o.system.threads = 2;
  o.system.track_energy = true;
  const TriaxialResult r = RunTriaxial(pk, m, o);
  const EnergyBalance& b = r.loading_energy;
  const EnergyLedger& e = b.ledger;
  INFO("work " << e.boundary_work << " stored " << b.StoredChange() << " damping "
               << e.local_damping << " slip " << e.contact_slip << " rolling " << e.rolling_slip
               << " dashpot " << e.dashpot << " platen " << e.platen_slip << " bonds "
               << e.bond_breakage << " dropped " << e.history_dropped << " gap " << b.Gap());
  REQUIRE(e.boundary_work > 0);
  CHECK(std::fabs(b.RelativeGap()) < 0.01);
  // Every term is in play, so the balance tests each of them.
  CHECK(e.local_damping > 0);
  CHECK(e.contact_slip > 0);
  CHECK(e.rolling_slip > 0);
  CHECK(e.dashpot > 0);
  CHECK(e.platen_slip > 0);
  CHECK(e.bond_breakage > 0);
  CHECK(e.history_dropped > 0);
  CHECK(b.end.gap_potential < 0);
  WARN("energy balance gap " << b.RelativeGap());
}

TEST_CASE("tracking the energy leaves the trajectory bit-identical", "[energy]") {
  PackingOptions po;
  po.geometry.scale = 5;
  po.seed = 3;
  const Packing pk = GeneratePacking(po);
  PhysicsModel m = SingleMaterialModel(MicroParameters{});
  ApplyEffects(
      {{"rolling_resistance", {{"friction", 0.1}}}, {"platen_friction", {{"friction", 0.3}}}}, m);
  TriaxialOptions o;
  o.axial_strain = 0.01;
  o.snapshot_strains = {};
  const TriaxialResult a = RunTriaxial(pk, m, o);
  o.system.track_energy = true;
  const TriaxialResult b = RunTriaxial(pk, m, o);
  REQUIRE(a.curve.size() == b.curve.size());
  for (size_t k = 0; k < a.curve.size(); ++k)
    CHECK(std::memcmp(&a.curve[k].deviator_stress, &b.curve[k].deviator_stress, 8) == 0);
  CHECK(a.loading_energy.ledger.boundary_work == 0);
  CHECK(b.loading_energy.ledger.boundary_work > 0);
}
