// Campaign runner: the same table however it runs (local pool, 1 rank, 3 MPI
// ranks), resumption after SIGKILL at random moments, and configuration errors.
#include <catch2/catch.hpp>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>

#include "runs/campaign/campaign_journal.h"
#include "runs/campaign/campaign_runner.h"
#include "runs/campaign/campaign_spec.h"
#include "test_files.h"

using namespace demcal;
using Catch::Matchers::Contains;
using demcal::testing::Fresh;
using demcal::testing::Shell;
using demcal::testing::Slurp;

namespace {
namespace fs = std::filesystem;

const char* kSpec = R"([campaign]
name = "runner-test"
[test]
kind = "ishigami"
sleep_s = SLEEP
[design]
method = "saltelli"
base = 32
[[parameter]]
name = "x1"
lower = -3.141592653589793
upper = 3.141592653589793
[[parameter]]
name = "x2"
lower = -3.141592653589793
upper = 3.141592653589793
[[parameter]]
name = "x3"
lower = -3.141592653589793
upper = 3.141592653589793
[outputs]
list = ["y"]
)";

std::string Spec(double sleep) {
  std::string s = kSpec;
  s.replace(s.find("SLEEP"), 5, std::to_string(sleep));
  return s;
}

}  // namespace

TEST_CASE("campaign spec: errors name the problem", "[campaign][inputs]") {
  CHECK_NOTHROW(ParseCampaignToml(Spec(0), "c.toml"));
  std::string bad = Spec(0);
  bad.replace(bad.find("\"x3\""), 4, "\"clay.frction\"");
  CHECK_THROWS_WITH(ParseCampaignToml(bad, "c.toml"), Contains("unknown parameter 'clay.frction'"));
  bad = Spec(0);
  bad.replace(bad.find("saltelli"), 8, "bogus");
  CHECK_THROWS_WITH(ParseCampaignToml(bad, "c.toml"), Contains("method"));
  bad = Spec(0);
  bad.replace(bad.find("[\"y\"]"), 5, "[\"peak\"]");
  CHECK_THROWS_WITH(ParseCampaignToml(bad, "c.toml"), Contains("unknown output 'peak'"));
  const CampaignSpec tri = ParseCampaignToml(
      "[test]\nkind = \"triaxial\"\n[design]\nmethod = \"lhs\"\nruns = 4\n"
      "[[parameter]]\nname = \"clay.effective_modulus\"\ndistribution = \"log-uniform\"\n"
      "lower = \"2 MPa\"\nupper = \"8 MPa\"\n[replicates]\nseeds = [1, 2]\n",
      "t.toml");
  CHECK(tri.parameters[0].a == 2e6);
  CHECK(tri.TotalRuns() == 8);
  CHECK_THROWS_WITH(ParseCampaignToml("[test]\nkind = \"triaxial\"\n[[parameter]]\nname = "
                                      "\"clay.friction\"\nlower = \"0.3 MPa\"\nupper = 0.5\n",
                                      "u.toml"),
                    Contains("not a unit of -"));
}

TEST_CASE("local pool, one rank and three MPI ranks give identical result tables",
          "[campaign][mpi]") {
  const fs::path dir = Fresh("campaign_mpi");
  std::ofstream(dir / "c.toml") << Spec(0.002);
  const std::string bin = DEMCAL_BINARY;
  const std::string spec = (dir / "c.toml").string();
  REQUIRE(Shell(bin + " campaign " + spec + " --quiet --no-report --out " +
                (dir / "pool").string()) == 0);
  REQUIRE(Shell(bin + " campaign " + spec + " --quiet --no-report --workers 1 --out " +
                (dir / "one").string()) == 0);
  const std::string a = Slurp(dir / "pool" / "results.csv");
  CHECK(a.size() > 1000);
  CHECK(a == Slurp(dir / "one" / "results.csv"));
#ifdef DEMCAL_WITH_MPI
  const std::string mpirun = "mpirun --allow-run-as-root --oversubscribe -np 3 ";
  REQUIRE(Shell(mpirun + bin + " campaign " + spec + " --quiet --no-report --out " +
                (dir / "mpi3").string() + " > " + (dir / "mpi.log").string() + " 2>&1") == 0);
  CHECK(a == Slurp(dir / "mpi3" / "results.csv"));
#else
  WARN("demcal is built without MPI (optional): the three-rank run is not made");
#endif
}

TEST_CASE("a campaign killed with SIGKILL at random moments resumes to the same table",
          "[campaign][resume]") {
  const fs::path dir = Fresh("campaign_kill");
  // 160 runs of 20 ms on 2 workers: ~1.6 s of work, more than five kills
  // at <= 0.2 s each can use up, so every one of the first five is a kill.
  std::ofstream(dir / "c.toml") << Spec(0.02);
  const std::string bin = DEMCAL_BINARY;
  const std::string spec = (dir / "c.toml").string();
  REQUIRE(Shell(bin + " campaign " + spec + " --quiet --no-report --out " +
                (dir / "ref").string()) == 0);
  std::mt19937 rng(12345);
  std::uniform_real_distribution<double> when(0.05, 0.2);
  int kills = 0;
  size_t lines_before = 0;
  for (int attempt = 0; attempt < 12 && kills < 5; ++attempt) {
    const std::string cmd = "timeout -s KILL " + std::to_string(when(rng)) + " " + bin +
                            " campaign " + spec + " --quiet --no-report --resume --out " +
                            (dir / "killed").string() + " > /dev/null 2>&1";
    const int rc = Shell(cmd);
    if (WIFEXITED(rc) && WEXITSTATUS(rc) == 137) ++kills;  // timeout's code for SIGKILL
    // Nothing finished is lost: the journal only grows.
    const std::string j = Slurp(dir / "killed" / "journal.csv");
    const size_t lines = std::count(j.begin(), j.end(), '\n');
    CHECK(lines >= lines_before);
    lines_before = lines;
  }
  CHECK(kills >= 5);
  REQUIRE(Shell(bin + " campaign " + spec + " --quiet --no-report --resume --out " +
                (dir / "killed").string()) == 0);
  CHECK(Slurp(dir / "killed" / "results.csv") == Slurp(dir / "ref" / "results.csv"));
  // No run is in the journal twice.
  const CampaignSpec s = ParseCampaignToml(Slurp(dir / "c.toml"), "c.toml");
  const std::string j = Slurp(dir / "killed" / "journal.csv");
  CHECK(static_cast<size_t>(std::count(j.begin(), j.end(), '\n')) == s.TotalRuns() + 3);
}

TEST_CASE("a campaign stopped by SIGTERM says how to go on, and --resume finishes it",
          "[campaign][resume]") {
  const fs::path dir = Fresh("campaign_term");
  std::ofstream(dir / "c.toml") << Spec(0.02);
  const std::string bin = DEMCAL_BINARY;
  const std::string spec = (dir / "c.toml").string();
  const std::string run =
      bin + " campaign " + spec + " --quiet --no-report --out " + (dir / "out").string();
  const int rc = Shell("timeout -s TERM 0.5 " + run + " > " + (dir / "err.txt").string() + " 2>&1");
  REQUIRE(WIFEXITED(rc));
  CHECK(WEXITSTATUS(rc) == 124);  // timeout's code: the command ended by the signal
  CHECK_THAT(Slurp(dir / "err.txt"), Contains("start the same command with --resume"));
  REQUIRE(Shell(run + " --resume > /dev/null 2>&1") == 0);
  const CampaignSpec s = ParseCampaignToml(Slurp(dir / "c.toml"), "c.toml");
  const std::string j = Slurp(dir / "out" / "journal.csv");
  CHECK(static_cast<size_t>(std::count(j.begin(), j.end(), '\n')) == s.TotalRuns() + 3);
}

TEST_CASE("a journal from another configuration is refused", "[campaign][resume]") {
  const fs::path dir = Fresh("campaign_other");
  CampaignOptions o;
  o.out_dir = (dir / "out").string();
  o.quiet = true;
  o.report = false;
  RunCampaignLocal(ParseCampaignToml(Spec(0), "a.toml"), o);
  o.resume = true;
  CHECK_THROWS_WITH(RunCampaignLocal(ParseCampaignToml(Spec(0.001), "b.toml"), o),
                    Contains("different campaign configuration"));
  o.resume = false;
  CHECK_THROWS_WITH(RunCampaignLocal(ParseCampaignToml(Spec(0), "a.toml"), o),
                    Contains("--resume"));
}

TEST_CASE("a failing run is recorded with its error and the campaign goes on", "[campaign]") {
  const fs::path dir = Fresh("campaign_fail");
  // Bond radius multiplier 0 is invalid: every run fails, none throws.
  const CampaignSpec s = ParseCampaignToml(
      "[test]\nkind = \"tensile\"\n[design]\nmethod = \"factorial\"\nlevels = 2\n"
      "[[parameter]]\nname = \"geogrid.bond_radius_multiplier\"\nlower = -1\nupper = 0\n"
      "[outputs]\nlist = [\"ultimate_tension_kN_per_m\"]\n",
      "f.toml");
  CampaignOptions o;
  o.out_dir = dir.string();
  o.quiet = true;
  const CampaignSummary sum = RunCampaignLocal(s, o);
  CHECK(sum.total == 2);
  CHECK(sum.failed == 2);
  const std::string r = Slurp(dir / "results.csv");
  CHECK_THAT(r, Contains("failed"));
  CHECK_THAT(r, Contains("bond_radius_multiplier"));
}

TEST_CASE("a DEM campaign reports measuring-sphere outputs", "[campaign]") {
  const fs::path dir = Fresh("campaign_dem");
  const CampaignSpec s = ParseCampaignToml(
      "[test]\nkind = \"triaxial\"\nscale = 4\nstrain = 0.02\n[design]\nmethod = \"lhs\"\n"
      "runs = 2\n[[parameter]]\nname = \"clay.friction\"\nlower = 0.2\nupper = 0.4\n"
      "[outputs]\nlist = [\"peak_deviator_kPa\", \"sphere2_porosity\", "
      "\"sphere2_coordination_number\", \"sphere2_porosity_sd\"]\n",
      "dem.toml");
  CampaignOptions o;
  o.out_dir = dir.string();
  o.quiet = true;
  o.report = false;
  o.cache_dir = (dir / "cache").string();
  REQUIRE(RunCampaignLocal(s, o).failed == 0);
  CampaignJournal j((dir / "journal.csv").string(), s, true);
  for (const auto& [i, row] : j.rows()) {
    CHECK(row.outcome.outputs[0] > 0);
    CHECK(row.outcome.outputs[1] > 0.1);
    CHECK(row.outcome.outputs[1] < 0.6);
    CHECK(row.outcome.outputs[2] > 2);
    CHECK(row.outcome.outputs[3] >= 0);
  }
}
