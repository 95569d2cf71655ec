// The kernel's results are keyed by kPhysicsVersion (kernel/physics_version.h):
// packings, journaled runs and journals of another version are not served.
// This test holds the fingerprint of a small run's results at the current
// version, so a change of the kernel that moves any result (a law, a sum's
// order, the packing) without a new version fails here, before a stale
// journal can serve the old kernel's curves as the new one's.
#include <catch2/catch.hpp>
#include <filesystem>
#include <fstream>

#include "calibrate/model_evaluator.h"
#include "kernel/effects/effect.h"
#include "kernel/physics_version.h"
#include "kernel/specimen.h"
#include "kernel/triaxial_protocol.h"
#include "runs/executor/append_journal.h"
#include "runs/executor/dem_runner.h"
#include "test_files.h"

using namespace demcal;
using Catch::Matchers::Contains;

namespace {

// A packing (growth, seating), bonds, consolidation and 1% of loading at
// ~200 particles, plain and with every effect that acts on plain soil on:
// every result digit that feeds the hash.
std::string KernelFingerprint(int threads) {
  PackingOptions po;
  po.geometry.scale = 5;
  po.seed = 3;
  po.threads = threads;
  const Packing pk = GeneratePacking(po);
  std::string text = po.Key() + "\n";
  for (size_t i = 0; i < pk.size(); ++i)
    text += ExactNumber(pk.x[i]) + ExactNumber(pk.y[i]) + ExactNumber(pk.z[i]) + "\n";
  for (bool effects : {false, true}) {
    PhysicsModel model = SingleMaterialModel(MicroParameters{});
    if (effects)
      ApplyEffects({{"rolling_resistance", {{"friction", 0.1}}},
                    {"platen_friction", {{"friction", 0.3}}},
                    {"membrane_restraint", {{"modulus_thickness", 500}}},
                    {"undrained_pore_pressure", {{"fluid_modulus_over_porosity", 1e6}}},
                    {"bond_strength_scatter", {{"coefficient_of_variation", 0.3}}},
                    {"viscous_damping", {{"critical_ratio", 0.1}}},
                    {"suction_cohesion", {{"suction", 5e3}}}},
                   model);
    TriaxialOptions o;
    o.axial_strain = 0.01;
    o.snapshot_strains = {};
    o.system.threads = threads;
    const TriaxialResult r = RunTriaxial(pk, model, o);
    text += std::to_string(r.bonds_installed) + " " + std::to_string(r.breaks.size()) + "\n";
    for (const CurvePoint& p : r.curve)
      text += ExactNumber(p.axial_strain) + ExactNumber(p.deviator_stress) +
              ExactNumber(p.volumetric_strain) + "\n";
  }
  return TextHash(text);
}

}  // namespace

TEST_CASE("the kernel's results are those of its physics version", "[physics_version]") {
  // The fingerprint of version kPhysicsVersion's results on this build
  // (bit-deterministic for any thread count). When the kernel's results
  // change on purpose, raise kPhysicsVersion and put the new fingerprint
  // here (the failure prints it).
  const char* const kFingerprint = "774d3bf5debe80e2";
  REQUIRE(kPhysicsVersion == 2);
  const std::string got = KernelFingerprint(2);
  INFO("the kernel's results changed: fingerprint "
       << got << ", version " << kPhysicsVersion << " was " << kFingerprint
       << ". If that is meant, raise kPhysicsVersion in kernel/physics_version.h and set "
          "kFingerprint (and the REQUIRE above) to the new values");
  CHECK(got == kFingerprint);
  CHECK(KernelFingerprint(1) == got);  // any thread count
}

TEST_CASE("keys and journals name the physics version after the first") {
  CHECK(PhysicsVersionTag(1).empty());  // version 1's keys are those before versions
  CHECK(PhysicsVersionTag(2) == " physics=2");
  // A journal whose first line names another version is refused with the
  // versions and what to do; a reused one offers none of its runs.
  const auto dir = testing::Fresh("physics_version");
  const std::string path = (dir / "journal.csv").string();
  { DemRunner made(path, "h", false, (dir / "cache").string(), 1, 1); }
  std::string text;
  {
    std::ifstream in(path);
    std::getline(in, text, '\0');
  }
  std::string first = text.substr(0, text.find('\n'));
  const std::string tag = PhysicsVersionTag();  // this version's, to be replaced
  if (!tag.empty() && first.size() >= tag.size() &&
      first.compare(first.size() - tag.size(), tag.size(), tag) == 0)
    first.erase(first.size() - tag.size());
  {
    std::ofstream out(path);
    out << first << " physics=" << kPhysicsVersion + 1 << text.substr(text.find('\n'));
  }
  CHECK_THROWS_AS(DemRunner(path, "h", true, (dir / "cache").string(), 1, 1), StaleJournalError);
  CHECK_THROWS_WITH(DemRunner(path, "h", true, (dir / "cache").string(), 1, 1),
                    Contains("physics version " + std::to_string(kPhysicsVersion + 1)) &&
                        Contains("another --out"));
  DemRunner other((dir / "other.csv").string(), "h", false, (dir / "cache").string(), 1, 1);
  CHECK(other.ImportRuns(path) == 0);
}
