// Bad input gets a clear error that names the problem.
#include <catch2/catch.hpp>

#include "kernel/effects/effect.h"
#include "kernel/geogrid.h"
#include "kernel/specimen.h"
#include "kernel/triaxial_protocol.h"
#include "runs/files/effect_spec.h"
#include "runs/files/params_file.h"
#include "runs/files/units.h"
#include "test_helpers.h"

using namespace demcal;
using Catch::Matchers::Contains;

TEST_CASE("units: numbers are SI, strings convert, wrong kinds are refused", "[inputs]") {
  CHECK(ParseQuantity("4.4 MPa", "Pa") == Approx(4.4e6));
  CHECK(ParseQuantity("33kPa", "Pa") == Approx(33e3));
  CHECK(ParseQuantity("2.65 g/cm^3", "kg/m^3") == Approx(2650));
  CHECK(ParseQuantity("0.3", "-") == Approx(0.3));
  CHECK_THROWS_WITH(ParseQuantity("4.4 mm", "Pa"), Contains("not a unit of Pa"));
  CHECK_THROWS_WITH(ParseQuantity("soft", "Pa"), Contains("not a number"));
}

TEST_CASE("params TOML: values, unknown keys and sections, bad values", "[inputs]") {
  const ModelParameters p = ParseParamsToml(
      "[clay]\nfriction = 0.25\neffective_modulus = \"5 MPa\"\nbond_cohesion = 2e4\n", "t.toml");
  CHECK(p.clay.friction == 0.25);
  CHECK(p.clay.effective_modulus == Approx(5e6));
  CHECK(p.clay.bond_cohesion == 2e4);
  CHECK(p.clay.bond_tensile_strength == 15e3);  // default kept
  CHECK_THROWS_WITH(ParseParamsToml("[clay]\nfrction = 0.3\n", "t.toml"),
                    Contains("unknown key 'frction'"));
  CHECK_THROWS_WITH(ParseParamsToml("[sand]\nfriction = 0.3\n", "t.toml"),
                    Contains("unknown section"));
  CHECK_THROWS_WITH(ParseParamsToml("[clay]\neffective_modulus = -4.4e6\n", "t.toml"),
                    Contains("effective_modulus"));
  CHECK_THROWS_WITH(ParseParamsToml("[clay]\nporosity = 1.2\n", "t.toml"), Contains("porosity"));
  CHECK_THROWS_WITH(ParseParamsToml("[clay]\nbond_cohesion = \"15 m\"\n", "t.toml"),
                    Contains("not a unit of Pa"));
  CHECK_THROWS_WITH(ParseParamsToml("[clay\n", "t.toml"), Contains("t.toml:1"));
  // Round trip.
  const ModelParameters back = ParseParamsToml(FormatParamsToml(p), "round.toml");
  CHECK(back.clay.effective_modulus == p.clay.effective_modulus);
  CHECK(back.effects.empty());
  CHECK(FormatParamsToml(p).find("effects") == std::string::npos);
}

TEST_CASE(
    "params TOML: [geogrid] rib_radius sets the ribs' width and the grid's defaults follow it",
    "[inputs][geogrid]") {
  const ModelParameters p = ParseParamsToml("[geogrid]\nrib_radius = \"2 mm\"\n", "r.toml");
  CHECK(p.grid_rib_radius == Approx(2e-3));
  CHECK(p.geogrid.bond_tensile_strength ==
        DefaultGeogridParameters(p.grid_rib_radius).bond_tensile_strength);
  // A value the section gives wins over the rib-scaled default.
  const ModelParameters q =
      ParseParamsToml("[geogrid]\nbond_cohesion = 1e8\nrib_radius = 0.002\n", "r.toml");
  CHECK(q.geogrid.bond_cohesion == 1e8);
  CHECK(q.geogrid.bond_effective_modulus == DefaultGeogridParameters(2e-3).bond_effective_modulus);
  const ModelParameters back = ParseParamsToml(FormatParamsToml(p), "round.toml");
  CHECK(back.grid_rib_radius == p.grid_rib_radius);
  CHECK(back.geogrid.bond_tensile_strength == p.geogrid.bond_tensile_strength);
  // The default is not written, so files and run keys without it stay as they were.
  CHECK(FormatParamsToml(ModelParameters{}).find("rib_radius") == std::string::npos);
  CHECK_THROWS_WITH(ParseParamsToml("[geogrid]\nrib_radius = \"1.5 mm\"\n", "r.toml"),
                    Contains("rib_radius") && Contains("whole multiple"));
  CHECK_THROWS_WITH(ParseParamsToml("[geogrid]\nrib_radius = \"2 kPa\"\n", "r.toml"),
                    Contains("rib_radius"));
}

TEST_CASE("params TOML: bond_bending_factor is read, written only when set, range-checked",
          "[inputs][geogrid]") {
  const ModelParameters p = ParseParamsToml("[geogrid]\nbond_bending_factor = 0.01\n", "b.toml");
  CHECK(p.geogrid.bond_bending_factor == 0.01);
  CHECK(p.clay.bond_bending_factor == 1.0);
  const std::string text = FormatParamsToml(p);
  CHECK(text.find("bond_bending_factor = 0.01") != std::string::npos);
  CHECK(ParseParamsToml(text, "round.toml").geogrid.bond_bending_factor == 0.01);
  // At its default it is not written, so files and run keys stay as they were.
  CHECK(FormatParamsToml(ModelParameters{}).find("bond_bending_factor") == std::string::npos);
  CHECK_THROWS_WITH(ParseParamsToml("[geogrid]\nbond_bending_factor = 0\n", "b.toml"),
                    Contains("bond_bending_factor"));
  CHECK_THROWS_WITH(ParseParamsToml("[clay]\nbond_bending_factor = 2\n", "b.toml"),
                    Contains("bond_bending_factor"));
}

TEST_CASE("params TOML: [effects.NAME] switches effects on, checked like --effect", "[inputs]") {
  const ModelParameters p = ParseParamsToml(
      "[clay]\nfriction = 0.4\n[effects.undrained_pore_pressure]\n"
      "fluid_modulus_over_porosity = \"1.5 MPa\"\n",
      "e.toml");
  REQUIRE(p.effects.size() == 1);
  CHECK(p.effects[0].name == "undrained_pore_pressure");
  CHECK(p.effects[0].values.at("fluid_modulus_over_porosity") == Approx(1.5e6));
  const ModelParameters back = ParseParamsToml(FormatParamsToml(p), "round.toml");
  REQUIRE(back.effects.size() == 1);
  CHECK(back.effects[0].values == p.effects[0].values);
  CHECK_THROWS_WITH(
      ParseParamsToml("[effects.glue]\nx = 1\n", "e.toml"),
      Contains("[effects.glue]: unknown effect 'glue'") && Contains("suction_cohesion"));
  CHECK_THROWS_WITH(ParseParamsToml("[effects.undrained_pore_pressure]\nmodulus = 1e6\n", "e.toml"),
                    Contains("e.toml: [effects.undrained_pore_pressure]") &&
                        Contains("has no parameter 'modulus'") &&
                        Contains("fluid_modulus_over_porosity"));
  CHECK_THROWS_WITH(ParseParamsToml("[effects.undrained_pore_pressure]\n"
                                    "fluid_modulus_over_porosity = -5\n",
                                    "e.toml"),
                    Contains("e.toml: [effects.undrained_pore_pressure]"));
}

TEST_CASE("effects: unknown names, parameters and out-of-bounds values", "[inputs][effects]") {
  PhysicsModel m = SingleMaterialModel(MicroParameters{});
  CHECK_THROWS_WITH(ApplyEffects({ParseEffectSpec("rolling:friction=0.1")}, m),
                    Contains("unknown effect 'rolling'"));
  CHECK_THROWS_WITH(ApplyEffects({ParseEffectSpec("rolling_resistance:mu=0.1")}, m),
                    Contains("no parameter 'mu'"));
  CHECK_THROWS_WITH(ApplyEffects({ParseEffectSpec("platen_friction:friction=-1")}, m),
                    Contains("outside"));
  ApplyEffects({ParseEffectSpec("rolling_resistance:friction=0.2")}, m);
  CHECK(Coeffs<RollingResistance>(m.pair[0][0]).friction == 0.2);
  CHECK(m.HasContactMoments());
  // Every effect is off at its neutral values.
  for (const auto& e : EffectTable())
    for (const auto& p : e.parameters) {
      CHECK(p.neutral >= p.lower);
      CHECK(p.neutral <= p.upper);
      CHECK_FALSE(p.unit.empty());
    }
}

TEST_CASE("a time step above the critical one is refused as unstable", "[inputs]") {
  using namespace demcal::testing;
  PhysicsModel model = SingleMaterialModel(Material(1e6));
  DemSystem s = TwoSpheres(1e-3, 1e-3, 2e-3, model, true, 1.0);
  CHECK_THROWS_WITH(s.Step(), Contains("unstable"));
}

TEST_CASE("a blow-up mid-run stops with a message", "[inputs]") {
  using namespace demcal::testing;
  PhysicsModel model = SingleMaterialModel(Material(1e6));
  DemSystem s = TwoSpheres(1e-3, 1e-3, 2.5e-3, model, true);
  s.Step();
  s.particles().vx[0] = 1e4;  // a numerical explosion
  CHECK_THROWS_AS(s.Step(), SimulationError);
}

TEST_CASE("the blow-up test is per particle, against its own radius", "[inputs]") {
  using namespace demcal::testing;
  PhysicsModel model = SingleMaterialModel(Material(1e6));
  // A 1 mm sphere far from a 0.01 mm one (as a particle shrunk round a rib).
  DemSystem s = TwoSpheres(1e-3, 1e-5, 5e-3, model, true);
  s.Step();
  // 5% of its own radius per step: fast, but not unstable, although it is
  // five times the small sphere's radius.
  s.particles().vx[0] = 0.05e-3 / s.timestep();
  CHECK_NOTHROW(s.Step());
  s.particles().vx[0] = 0.2e-3 / s.timestep();
  CHECK_THROWS_WITH(s.Step(), Contains("of its radius") && Contains("radius 0.001 m"));
}

TEST_CASE("options validation names the bad field", "[inputs]") {
  std::string err;
  TriaxialOptions o;
  o.axial_strain = 15;  // percent instead of a fraction
  CHECK_FALSE(o.IsValid(&err));
  CHECK_THAT(err, Contains("fraction"));
  PackingOptions p;
  p.geometry.scale = 40;
  CHECK_FALSE(p.IsValid(&err));
  CHECK_THAT(err, Contains("scale"));
  MicroParameters m;
  m.bond_effective_modulus = -1;
  CHECK_FALSE(m.IsValid(&err));
  CHECK_THAT(err, Contains("bond_effective_modulus"));
}
