// The calibration loop on DEM runs: configuration and data errors, a
// known-answer calibration on a small specimen (recordings made by demcal
// with other packing seeds, fitted back), SIGKILL/resume to the same result,
// and a journal of another configuration refused.
#include <algorithm>
#include <catch2/catch.hpp>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <random>
#include <sstream>

#include "calibrate/calibration/calibration_config.h"
#include "kernel/geogrid.h"
#include "kernel/stop_request.h"
#include "objectives/curve_objective.h"
#include "objectives/lab_data.h"
#include "objectives/lab_import.h"
#include "runs/executor/dem_runner.h"
#include "runs/files/calibration_file.h"
#include "runs/files/params_file.h"
#include "runs/jobs/calibration_job.h"
#include "runs/jobs/synthetic_lab.h"
#include "test_files.h"

using namespace demcal;
using Catch::Matchers::Contains;
using demcal::testing::Fresh;
using demcal::testing::Shell;
using demcal::testing::Slurp;

namespace {
namespace fs = std::filesystem;

// Small and quick: ~400 particles, 5% strain, two packings averaged (four
// for the calibration on other packings than the recordings'). At
// this size one packing's peak differs from another's by ~10% (s.d.), which
// is what limits recovery here (docs/calibration.md).
const char* kKnownAnswerConfig = R"([calibration]
scale = 4
strain = 0.05
packing_seeds = [1, 2]
robustness_seeds = []
stages = ["clay", "validation"]
[stages.clay]
free = ["clay.friction", "clay.effective_modulus"]
global = "none"
local = "ceres"
ceres_iterations = 6
derivative_step = 0.03
)";

// Quiet recordings of plain tests at ~400 particles on packing 101 (not a
// calibration packing), no tensile target.
SyntheticLabOptions SmallPlainOptions(const std::vector<double>& sigma3_kpa, double strain) {
  SyntheticLabOptions so;
  so.sigma3_kpa = sigma3_kpa;
  so.layers = {0};
  so.seeds = {101};
  so.scale = 4;
  so.strain = strain;
  so.tensile = false;
  so.quiet = true;
  return so;
}

// Recordings by demcal of plain tests at Table 5's parameters.
LabData SmallPlainLab(const std::vector<double>& sigma3_kpa, double strain,
                      const std::string& cache_dir) {
  SyntheticLabOptions so = SmallPlainOptions(sigma3_kpa, strain);
  so.cache_dir = cache_dir;
  return ParseLabCsv(MakeSyntheticLab(ModelParameters{}, so).csv, "synthetic");
}

// A fresh folder with those recordings at 50 and 200 kPa to 5% strain, the
// seed's tensile target, and quiet calibrations on the folder's cache.
struct SmallPlainCase {
  explicit SmallPlainCase(const std::string& name)
      : dir(Fresh(name)),
        lab(SmallPlainLab({50, 200}, 0.05, (dir / "cache").string())),
        target(ParseTensileCsv(SeedTensileCsv(), "t.csv")) {}
  // Calibrates with `config`, writing to dir / out.
  CalibrationSummary Run(const CalibrationConfig& config, const std::string& out) const {
    CalibrationRunOptions o;
    o.quiet = true;
    o.cache_dir = (dir / "cache").string();
    o.out_dir = (dir / out).string();
    return RunCalibration(config, lab, target, o);
  }
  CalibrationSummary Run(const std::string& toml, const std::string& out) const {
    return Run(ParseCalibrationToml(toml, out + ".toml"), out);
  }
  fs::path dir;
  LabData lab;
  TensileTarget target;
};
}  // namespace

TEST_CASE("calibration config: errors name the key and what to do", "[calibration][inputs]") {
  CHECK_NOTHROW(ParseCalibrationToml(kKnownAnswerConfig, "k.toml"));
  CHECK_THROWS_WITH(ParseCalibrationToml("[calibration]\nscael = 3\n", "c.toml"),
                    Contains("unknown key 'scael'") && Contains("known keys"));
  CHECK_THROWS_WITH(ParseCalibrationToml("[stages.clay]\nfree = [\"clay.fricton\"]\n", "c.toml"),
                    Contains("unknown parameter 'clay.fricton'"));
  CHECK_THROWS_WITH(ParseCalibrationToml("[parameters.\"clay.frction\"]\nvalue = 1\n", "c.toml"),
                    Contains("clay.frction") && Contains("unknown parameter"));
  // Bounds that exclude the start point.
  CHECK_THROWS_WITH(
      ParseCalibrationToml("[parameters.\"clay.effective_modulus\"]\nlower = \"10 MPa\"\n"
                           "upper = \"100 MPa\"\n",
                           "c.toml"),
      Contains("clay.effective_modulus") && Contains("outside its bounds"));
  CHECK_THROWS_WITH(
      ParseCalibrationToml("[parameters.\"clay.effective_modulus\"]\nvalue = \"4 m\"\n", "c.toml"),
      Contains("effective_modulus"));
  CHECK_THROWS_WITH(
      ParseCalibrationToml("[calibration]\nstages = [\"clay\", \"glue\"]\n", "c.toml"),
      Contains("unknown calibration stage 'glue'"));
  CHECK_THROWS_WITH(ParseCalibrationToml("[stages.clay]\nglobal = \"pso\"\n", "c.toml"),
                    Contains("pso"));
  // The volume change's weight: a range, and in the identity only when set
  // (the journals written before it existed stay the default's).
  CHECK_THROWS_WITH(ParseCalibrationToml("[calibration]\nvolumetric_weight = -1\n", "c.toml"),
                    Contains("volumetric_weight must be in [0, 100]"));
  const CalibrationConfig quarter =
      ParseCalibrationToml("[calibration]\nvolumetric_weight = 0.25\n", "c.toml");
  CHECK(quarter.objective.weights.volumetric == 0.25);
  CHECK(quarter.Describe(false).find("volumetric_weight=0.25") != std::string::npos);
  CHECK(DefaultCalibrationConfig().Describe(false).find("volumetric_weight") == std::string::npos);
  // A new stage needs a kind, and takes its settings from that kind.
  CHECK_THROWS_WITH(ParseCalibrationToml("[stages.polish]\nfree = [\"clay.friction\"]\n", "c.toml"),
                    Contains("[stages.polish]") && Contains("kind = \"clay\""));
  CHECK_THROWS_WITH(ParseCalibrationToml("[stages.polish]\nkind = \"soil\"\n", "c.toml"),
                    Contains("unknown stage kind 'soil'"));
  CHECK_THROWS_WITH(ParseCalibrationToml("[stages.clay]\nkind = \"interface\"\n", "c.toml"),
                    Contains("built-in stage of another kind"));
  const CalibrationConfig polish = ParseCalibrationToml(
      "[calibration]\nstages = [\"clay\", \"polish\", \"validation\"]\n"
      "[stages.polish]\nkind = \"clay\"\nfree = [\"clay.friction\"]\nglobal = \"none\"\n",
      "c.toml");
  CHECK(polish.stage.at("polish").kind == StageKind::kClay);
  CHECK(polish.stage.at("polish").free == std::vector<std::string>{"clay.friction"});
  CHECK(polish.stage.at("polish").optimizer.ceres_iterations ==
        DefaultCalibrationConfig().stage.at("clay").optimizer.ceres_iterations);
  CHECK_THROWS_WITH(CheckStageName(polish, "glue"),
                    Contains("unknown calibration stage 'glue'") && Contains("polish"));
  const CalibrationConfig c = ParseCalibrationToml(
      "[parameters.\"clay.effective_modulus\"]\nvalue = \"40 MPa\"\n"
      "[stages.interface]\nsigma3 = [50, 200]\n"
      "free = [\"effect.grid_interface_adhesion.strength_ratio\"]\n",
      "c.toml");
  CHECK(c.space.Find("clay.effective_modulus")->value == 40e6);
  CHECK(c.stage.at("interface").sigma3_kpa == std::vector<double>{50, 200});
  CHECK(c.space.Find("effect.grid_interface_adhesion.strength_ratio")->value == 0.0);
  CHECK_THROWS_WITH(ParseCalibrationToml("[calibration]\ndrainage = \"partial\"\n", "c.toml"),
                    Contains("drainage = \"partial\" is not known"));
  // The grid's rib radius: geometry a config sets (the grid's bond start
  // values follow it), never frees; at its default it keys nothing.
  const CalibrationConfig ribs =
      ParseCalibrationToml("[parameters.\"geogrid.rib_radius\"]\nvalue = \"2 mm\"\n", "c.toml");
  CHECK(ribs.space.Find("geogrid.bond_tensile_strength")->value ==
        DefaultGeogridParameters(2e-3).bond_tensile_strength);
  CHECK(ribs.space.Find("geogrid.bond_effective_modulus")->value ==
        DefaultGeogridParameters(2e-3).bond_effective_modulus);
  CHECK(ParamsFromSpace(ribs.space).grid_rib_radius == Approx(2e-3));
  CHECK(ribs.Describe() != DefaultCalibrationConfig().Describe());
  CHECK(DefaultCalibrationConfig().Describe().find("rib_radius") == std::string::npos);
  CHECK_THROWS_WITH(
      ParseCalibrationToml("[parameters.\"geogrid.rib_radius\"]\nvalue = \"1.5 mm\"\n", "c.toml"),
      Contains("whole multiple"));
  CHECK_THROWS_WITH(
      ParseCalibrationToml("[stages.interface]\nfree = [\"geogrid.rib_radius\"]\n", "c.toml"),
      Contains("geogrid.rib_radius, which is geometry"));
  DemRequest one, two;
  two.params.grid_rib_radius = 2e-3;
  one.layers = two.layers = 1;
  CHECK(RunKey(one) != RunKey(two));
  two.params.grid_rib_radius = 1e-3;
  CHECK(RunKey(one) == RunKey(two));
  // The ribs' bending factor: a micro-parameter added after journals
  // existed, keyed and described only when set.
  two.params.geogrid.bond_bending_factor = 0.01;
  CHECK(RunKey(one) != RunKey(two));
  two.params.geogrid.bond_bending_factor = 1.0;
  CHECK(RunKey(one) == RunKey(two));
  CHECK(DefaultCalibrationConfig().Describe().find("bending") == std::string::npos);
  const CalibrationConfig flexible = ParseCalibrationToml(
      "[parameters.\"geogrid.bond_bending_factor\"]\nvalue = 0.01\n", "c.toml");
  CHECK(flexible.Describe() != DefaultCalibrationConfig().Describe());
  CHECK(ParamsFromSpace(flexible.space).geogrid.bond_bending_factor == 0.01);
}

TEST_CASE("drainage = from_lab: undrained recordings free the pore-fluid modulus",
          "[calibration][inputs]") {
  LabData undrained, drained;
  undrained.metadata["drainage"] = "undrained";
  CalibrationConfig d = DefaultCalibrationConfig();
  CHECK(d.drainage == "drained");
  // The default ignores the recordings' drainage line.
  CHECK(ResolveDrainage(d, undrained).Describe() == d.Describe());
  d.drainage = "from_lab";
  const CalibrationConfig u = ResolveDrainage(d, undrained);
  const auto& free = u.stage.at("clay").free;
  CHECK(std::count(free.begin(), free.end(), kPoreFluidParameter) == 1);
  const CalibrationParameter* p = u.space.Find(kPoreFluidParameter);
  CHECK(p->value == kPoreFluidStart);
  CHECK(p->lower == kPoreFluidLower);
  CHECK(p->upper == kPoreFluidUpper);
  CHECK(p->log_scale);
  std::string err;
  CHECK(u.IsValid(&err));
  // Twice is the same as once (a free list is not extended again).
  CHECK(ResolveDrainage(u, undrained).stage.at("clay").free == free);
  // Drained or undeclared recordings, or drainage forced in the config: unchanged.
  CHECK(ResolveDrainage(d, drained).stage.at("clay").free == d.stage.at("clay").free);
  CalibrationConfig forced = d;
  forced.drainage = "drained";
  CHECK(ResolveDrainage(forced, undrained).Describe() == forced.Describe());
  forced.drainage = "undrained";
  CHECK(ResolveDrainage(forced, drained).space.Find(kPoreFluidParameter)->value == kPoreFluidStart);
  // A start value the config set is kept.
  CalibrationConfig set = d;
  set.space.Find(kPoreFluidParameter)->value = 4e6;
  CHECK(ResolveDrainage(set, undrained).space.Find(kPoreFluidParameter)->value == 4e6);
}

TEST_CASE("the default calibration fits suction cohesion after the clay stage", "[calibration]") {
  const CalibrationConfig d = DefaultCalibrationConfig();
  CHECK(d.stages ==
        std::vector<std::string>{"geogrid", "clay", "cohesion", "interface", "validation"});
  const StageConfig& h = d.stage.at("cohesion");
  CHECK(h.kind == StageKind::kClay);
  CHECK(h.free == std::vector<std::string>{"clay.friction", kSuctionParameter});
  // The clay stage runs without suction: it starts at its neutral value, so
  // the clay stage's runs are those of a model without the effect.
  const CalibrationParameter* p = d.space.Find(kSuctionParameter);
  CalibrationParameter neutral;
  REQUIRE(LookupParameter(kSuctionParameter, &neutral));
  CHECK(p->value == neutral.value);
  CHECK(p->lower == 0);
  CHECK(p->upper == kSuctionUpper);
  CHECK_FALSE(p->log_scale);
  const auto& clay_free = d.stage.at("clay").free;
  CHECK(std::find(clay_free.begin(), clay_free.end(), kSuctionParameter) == clay_free.end());
  std::string err;
  CHECK(d.IsValid(&err));
}

TEST_CASE("a run's key leaves out geogrid-only effects on a plain test, and only there",
          "[calibration][journal]") {
  DemRequest plain;
  plain.layers = 0;
  DemRequest with = plain;
  with.effects = {{"grid_interface_suction", {{"suction", 5e4}}}};
  CHECK(RunKey(with) == RunKey(plain));  // the plain test runs without it: same run
  with.effects.push_back({"platen_friction", {{"friction", 0.2}}});
  CHECK(RunKey(with) != RunKey(plain));
  DemRequest reinforced = plain, reinforced_with = plain;
  reinforced.layers = reinforced_with.layers = 1;
  reinforced_with.effects = {{"grid_interface_adhesion", {{"strength_ratio", 3.0}}}};
  CHECK(RunKey(reinforced_with) != RunKey(reinforced));
}

TEST_CASE("a stop asked for ends the runs at their next check, journaling none as failed",
          "[calibration][journal]") {
  // What the Python module does on Ctrl-C (kernel/stop_request.h): the
  // runs throw StopRequestedError instead of finishing, the executor lets
  // it through (not a failed result) and journals nothing for them; once
  // the request is cleared the same runner goes on and journals them.
  const fs::path dir = Fresh("stop_request");
  const std::string cache = (dir / "cache").string(), journal = (dir / "journal.csv").string();
  DemRequest rq;
  rq.scale = 5;
  rq.strain = 0.03;
  RunDemRequest(rq, cache, 1);  // the packing, so the stop falls in the test itself
  RequestStop();
  CHECK_THROWS_AS(RunDemRequest(rq, cache, 1), StopRequestedError);
  DemRequest other = rq;
  other.sigma3_kpa = 50;
  {
    DemRunner runner(journal, "h", false, cache, 2, 1);
    CHECK_THROWS_AS(runner.Run({rq, other}), StopRequestedError);
  }
  const auto lines = [&] {
    std::ifstream f(journal);
    return std::count(std::istreambuf_iterator<char>(f), std::istreambuf_iterator<char>(), '\n');
  };
  const auto header = lines();
  CHECK(header == 3);  // its title, hash and column names: no run
  ClearStopRequest();
  DemRunner again(journal, "h", true, cache, 2, 1);
  const std::vector<DemResult> r = again.Run({rq, other});
  CHECK(r[0].ok);
  CHECK(r[1].ok);
  CHECK(again.stats().dem_runs == 2);  // neither was replayed as failed
  CHECK(lines() == header + 2);
}

TEST_CASE("a run's loading ramp reaches the DEM and its key, only when set (the fullscale stage's)",
          "[calibration][journal]") {
  DemRequest abrupt;
  abrupt.scale = 4;
  abrupt.strain = 0.01;
  abrupt.inertial_number = 2.4e-3;  // a fast platen, as at full scale
  abrupt.params.clay.effective_modulus = 1e8;
  DemRequest ramped = abrupt;
  ramped.loading_ramp_strain = 0.002;
  CHECK(RunKey(ramped) != RunKey(abrupt));
  DemRequest zero = abrupt;
  zero.loading_ramp_strain = 0.0;
  CHECK(RunKey(zero) == RunKey(abrupt));  // earlier journals' keys are unchanged
  const std::string cache = Fresh("run_loading_ramp").string();
  const DemResult a = RunDemRequest(abrupt, cache, 1), b = RunDemRequest(ramped, cache, 1);
  REQUIRE(a.ok);
  REQUIRE(b.ok);
  REQUIRE(a.strain.size() == b.strain.size());
  size_t k = 1;
  while (k < a.strain.size() && a.strain[k] < 2e-4) ++k;
  // The abrupt start's stress wave against the ramp's start from rest; the
  // same specimen response at the end.
  CHECK(a.value[k] > 2 * b.value[k]);
  CHECK(b.value.back() == Approx(a.value.back()).epsilon(0.10));
  // The fullscale stage's setting: parsed, 0.2% by default, range-checked.
  CHECK(DefaultCalibrationConfig().full_scale_loading_ramp == 0.002);
  CHECK(ParseCalibrationToml("[calibration]\nfull_scale_loading_ramp = 0.001\n", "c.toml")
            .full_scale_loading_ramp == 0.001);
  CalibrationConfig bad = DefaultCalibrationConfig();
  bad.full_scale_loading_ramp = 0.1;  // half of the default 15% test or more
  std::string error;
  CHECK_FALSE(bad.IsValid(&error));
  CHECK(error.find("full_scale_loading_ramp") != std::string::npos);
}

TEST_CASE("a stage without its tests in the lab file is an error before any run",
          "[calibration][inputs]") {
  const fs::path dir = Fresh("calibration_noplain");
  LabData lab = ParseLabCsv(SeedLabCsv(), "seed.csv");
  std::vector<TriaxialRecord> reinforced;
  for (const auto& t : lab.tests)
    if (t.layers > 0) reinforced.push_back(t);
  lab.tests = reinforced;
  CalibrationRunOptions o;
  o.out_dir = (dir / "out").string();
  o.quiet = true;
  const TensileTarget target = ParseTensileCsv(SeedTensileCsv(), "t.csv");
  CHECK_THROWS_WITH(RunCalibration(DefaultCalibrationConfig(), lab, target, o),
                    Contains("no plain-soil tests") && Contains("stage 'clay'"));
  // Nothing ran: the journal holds its three header lines only.
  const std::string j = Slurp(dir / "out" / "journal.csv");
  CHECK(std::count(j.begin(), j.end(), '\n') == 3);
}

namespace {
// Recordings by demcal of plain tests at 50/100/200 kPa to 5% strain with a
// truth stiffer and more frictional than the start (Table 5), on `seeds`,
// written to dir/lab.csv with kKnownAnswerConfig beside it.
// The calibration's packings are the recordings' (own) or 1-4 (other).
std::string KnownAnswerLab(const fs::path& dir, const std::vector<uint64_t>& seeds, bool own) {
  ModelParameters truth;
  truth.clay.friction = 0.45;
  truth.clay.effective_modulus = 20e6;
  SyntheticLabOptions so = SmallPlainOptions({50, 100, 200}, 0.05);
  so.seeds = seeds;
  std::ofstream(dir / "lab.csv") << MakeSyntheticLab(truth, so).csv;
  std::string cfg = kKnownAnswerConfig;
  if (!own) {
    const std::string two = "packing_seeds = [1, 2]";
    cfg.replace(cfg.find(two), two.size(), "packing_seeds = [1, 2, 3, 4]");
  }
  std::ofstream(dir / "cal.toml") << cfg;
  std::ofstream(dir / "truth.toml") << FormatParamsToml(truth);
  return std::string(DEMCAL_BINARY) + " calibrate --quiet --no-plots --lab " +
         (dir / "lab.csv").string() + " --config " + (dir / "cal.toml").string();
}
}  // namespace

TEST_CASE("known answers are fitted back, and a killed calibration resumes to the same result",
          "[calibration][known-answer][resume][slow]") {
  // Recordings on the calibration's own packings (1-4): the truth is an
  // exact minimum, so what is recovered is the optimiser's and the
  // pipeline's doing, not the packings' (measured with two packings: mu
  // +0.05%, E* -1.5%, RMSE <= 0.4% of the peaks; docs/calibration.md "Known
  // answers").
  const fs::path dir = Fresh("calibration_known");
  const std::string cal = KnownAnswerLab(dir, {1, 2}, true), args = cal + " --out ";
  REQUIRE(Shell(args + (dir / "ref").string() + " > /dev/null") == 0);
  const auto j = nlohmann::json::parse(Slurp(dir / "ref" / "summary.json"));
  const double mu = j["parameters"]["clay.friction"], e = j["parameters"]["clay.effective_modulus"];
  INFO("friction " << mu << ", E* " << e);
  CHECK(mu == Approx(0.45).epsilon(0.05));
  CHECK(e == Approx(20e6).epsilon(0.05));
  for (const auto& t : j["tests"]) CHECK(t["rmse_relative"].get<double>() < 0.01);
  // Killed twice at random moments, then resumed: the same parameters and
  // history, and no run in the journal twice.
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> when(2.0, 15.0);
  int kills = 0;
  for (int k = 0; k < 2; ++k) {
    const int rc = Shell("timeout -s KILL " + std::to_string(when(rng)) + " " + args +
                         (dir / "killed").string() + " --resume > /dev/null 2>&1");
    if (WIFEXITED(rc) && WEXITSTATUS(rc) == 137) ++kills;  // timeout's code for SIGKILL
  }
  CHECK(kills == 2);  // each cut a calibration of minutes short
  REQUIRE(Shell(args + (dir / "killed").string() + " --resume > /dev/null") == 0);
  CHECK(Slurp(dir / "killed" / "calibrated.toml") == Slurp(dir / "ref" / "calibrated.toml"));
  CHECK(Slurp(dir / "killed" / "history.csv") == Slurp(dir / "ref" / "history.csv"));
  const std::string jr = Slurp(dir / "ref" / "journal.csv"),
                    jk = Slurp(dir / "killed" / "journal.csv");
  CHECK(std::count(jk.begin(), jk.end(), '\n') == std::count(jr.begin(), jr.end(), '\n'));
  // The resumed summary still counts every run: its own plus the earlier
  // processes' from the journal.
  const auto jkill = nlohmann::json::parse(Slurp(dir / "killed" / "summary.json"));
  CHECK(jkill["dem_runs"].get<size_t>() + jkill["resumed_dem_runs"].get<size_t>() ==
        j["dem_runs"].get<size_t>());
  CHECK(j["resumed_dem_runs"].get<size_t>() == 0);
  // Resuming with another configuration is refused.
  std::ofstream(dir / "other.toml")
      << std::string(kKnownAnswerConfig) + "function_tolerance = 1e-4\n";
  const int rc = Shell(std::string(DEMCAL_BINARY) + " calibrate --quiet --no-plots --lab " +
                       (dir / "lab.csv").string() + " --config " + (dir / "other.toml").string() +
                       " --resume --out " + (dir / "ref").string() + " > " +
                       (dir / "err.txt").string() + " 2>&1");
  CHECK(WEXITSTATUS(rc) == 2);
  CHECK_THAT(Slurp(dir / "err.txt"), Contains("different calibration configuration"));
}

TEST_CASE("a recorded volume change is fitted with q, and --hold-out volumetric fits q alone",
          "[calibration][known-answer][slow]") {
  // One drained test at 100 kPa, ~400 particles, to 5%, on the calibration's
  // own packing; the friction alone free. Recorded as made, the fit comes
  // back to the truth on both channels; with the recorded dilation made
  // half as large again, the fit must trade q against it and ends
  // elsewhere; held out, that distortion is not seen: the fit is the one of
  // the same recordings without a volume change, bit for bit.
  const fs::path dir = Fresh("calibration_volumetric");
  ModelParameters truth;
  truth.clay.friction = 0.45;
  SyntheticLabOptions so = SmallPlainOptions({100}, 0.05);
  so.seeds = {1};
  so.volumetric = true;
  so.noise_volumetric = 0;
  so.cache_dir = (dir / "cache").string();
  const LabData lab = ParseLabCsv(MakeSyntheticLab(truth, so).csv, "lab.csv");
  REQUIRE(lab.tests.size() == 1);
  REQUIRE(lab.tests[0].volumetric_strain.size() == lab.tests[0].axial_strain.size());
  double largest = 0;
  for (double v : lab.tests[0].volumetric_strain) largest = std::max(largest, std::fabs(v));
  REQUIRE(largest > 2 * kVolumetricScaleFloor);  // a volume change, not noise
  auto write = [&](const std::string& name, double dilation, bool with_volume) {
    std::ofstream f(dir / name);
    f << "sigma3_kPa,layers,axial_strain,deviator_stress_kPa"
      << (with_volume ? ",volumetric_strain" : "") << "\n";
    const TriaxialRecord& t = lab.tests[0];
    f.precision(17);
    for (size_t i = 0; i < t.axial_strain.size(); ++i) {
      f << "100,0," << t.axial_strain[i] << "," << t.deviator_stress_kpa[i];
      if (with_volume) f << "," << dilation * t.volumetric_strain[i];
      f << "\n";
    }
  };
  write("made.csv", 1.0, true);
  write("distorted.csv", 1.5, true);
  write("q_only.csv", 1.0, false);
  std::ofstream(dir / "cal.toml") << R"([calibration]
scale = 4
strain = 0.05
packing_seeds = [1]
robustness_seeds = []
stages = ["clay", "validation"]
[stages.clay]
free = ["clay.friction"]
global = "none"
local = "ceres"
ceres_iterations = 4
derivative_step = 0.03
)";
  auto calibrate = [&](const std::string& csv, const std::string& out, const std::string& extra,
                       const std::string& config = "cal.toml") {
    const std::string cmd = std::string(DEMCAL_BINARY) + " calibrate --quiet --lab " +
                            (dir / csv).string() + " --config " + (dir / config).string() +
                            " --cache " + (dir / "cache").string() + " --out " +
                            (dir / out).string() + extra + " > /dev/null 2>&1";
    REQUIRE(Shell(cmd) == 0);
    return nlohmann::json::parse(Slurp(dir / out / "summary.json"));
  };
  const auto made = calibrate("made.csv", "made", "");
  const double mu_made = made["parameters"]["clay.friction"];
  INFO("friction as made " << mu_made);
  // Another output folder reusing that journal's runs makes none.
  const auto again =
      calibrate("made.csv", "made_again",
                " --no-plots --reuse-runs " + (dir / "made" / "journal.csv").string());
  CHECK(again["dem_runs"].get<int>() == 0);
  CHECK(again["parameters"]["clay.friction"].get<double>() == mu_made);
  CHECK(mu_made == Approx(0.45).epsilon(0.03));
  REQUIRE(made["tests"].size() == 1);
  CHECK(made["tests"][0]["rmse_volumetric_relative"].get<double>() < 0.05);
  CHECK_THAT(Slurp(dir / "made" / "report.md"),
             Contains("The recorded volume change is fitted too") &&
                 Contains("fit_volumetric_sigma3_100kPa.png"));
  CHECK(fs::exists(dir / "made" / "fit_volumetric_sigma3_100kPa.png"));
  // The bridge takes the volume change's residuals as part of each test's
  // block (one specimen's noise) and reports its fit at the target scale;
  // here each target evaluation is the mean of two packings.
  {
    std::string cfg = Slurp(dir / "cal.toml");  // the same, bridged instead of validated
    cfg.replace(cfg.find("\"validation\""), 12, "\"bridge\"");
    cfg.replace(cfg.find("scale = 4\n"), 10,
                "scale = 4\ntarget_scale = 3.5\ntarget_packing_seeds = [1, 3]\n"
                "target_replicate_seeds = [2, 4]\n");
    std::ofstream(dir / "bridge.toml") << cfg << "[stages.bridge]\nmax_target_evaluations = 2\n";
  }
  const std::string bridge_cmd =
      std::string(DEMCAL_BINARY) + " calibrate --quiet --no-plots --lab " +
      (dir / "made.csv").string() + " --config " + (dir / "bridge.toml").string() + " --cache " +
      (dir / "cache").string() + " --out " + (dir / "bridge").string();
  REQUIRE(Shell(bridge_cmd + " > " + (dir / "bridge.txt").string() + " 2>&1") == 0);
  const auto bridged = nlohmann::json::parse(Slurp(dir / "bridge" / "summary.json"));
  CHECK(bridged["target_scale"].get<double>() == 3.5);
  REQUIRE(bridged["tests"].size() == 1);
  CHECK(bridged["tests"][0].contains("rmse_volumetric_relative"));
  CHECK(bridged["target_dem_runs"].get<int>() == 4);  // 2 evaluations x 1 test x 2 packings
  CHECK(bridged["bridge"]["target_packing_seeds"] == nlohmann::json({1, 3}));
  CHECK(bridged["bridge"]["target_replicate_seeds"] == nlohmann::json({2, 4}));
  const auto distorted = calibrate("distorted.csv", "distorted", " --no-plots");
  const double mu_distorted = distorted["parameters"]["clay.friction"];
  INFO("friction on the distorted volume change " << mu_distorted);
  CHECK(std::fabs(mu_distorted - mu_made) > 0.01 * mu_made);
  CHECK(distorted["tests"][0]["rmse_volumetric_relative"].get<double>() > 0.1);
  const auto held = calibrate("distorted.csv", "held", " --no-plots --hold-out volumetric");
  // A small weight for the volume change moves the fit less.
  {
    std::string cfg = Slurp(dir / "cal.toml");
    cfg.replace(cfg.find("[calibration]\n"), 14, "[calibration]\nvolumetric_weight = 0.2\n");
    std::ofstream(dir / "weighted.toml") << cfg;
  }
  const auto weighted = calibrate("distorted.csv", "weighted", " --no-plots", "weighted.toml");
  const double mu_weighted = weighted["parameters"]["clay.friction"];
  INFO("friction with the volume change weighted 0.2: " << mu_weighted);
  const auto q_only = calibrate("q_only.csv", "q_only", " --no-plots");
  const double mu_q = q_only["parameters"]["clay.friction"];
  CHECK(std::fabs(mu_weighted - mu_q) < std::fabs(mu_distorted - mu_q));
  CHECK(std::fabs(mu_weighted - mu_q) > 0);
  CHECK(held["parameters"]["clay.friction"].get<double>() ==
        q_only["parameters"]["clay.friction"].get<double>());
  CHECK_FALSE(held["tests"][0].contains("rmse_volumetric"));
}

TEST_CASE("known answers on other packings: the fit is at least as good as the truth's",
          "[calibration][known-answer][slow]") {
  // Recordings on packings 101-104, calibrated on 1-4: at ~400 particles the
  // two sets differ by a few percent of the peaks, and the calibration
  // compensates (measured on two builds: mu +8.3% / +4.6%, E* -14.5% /
  // -19.3%). What it must do is fit the recordings at least as well as the
  // truth does on its packings.
  const fs::path dir = Fresh("calibration_known_other");
  const std::string cal = KnownAnswerLab(dir, {101, 102, 103, 104}, false);
  REQUIRE(Shell(cal + " --out " + (dir / "fit").string() + " > /dev/null") == 0);
  REQUIRE(Shell(cal + " --params " + (dir / "truth.toml").string() + " --stages validation --out " +
                (dir / "truth").string() + " > /dev/null") == 0);
  const auto fit = nlohmann::json::parse(Slurp(dir / "fit" / "summary.json"));
  const auto truth = nlohmann::json::parse(Slurp(dir / "truth" / "summary.json"));
  auto validation = [](const nlohmann::json& j) -> double {
    for (const auto& st : j["stages"])
      if (st["name"] == "validation") return st["objective"].get<double>();
    return NAN;
  };
  INFO("objective at the fit " << validation(fit) << ", at the truth " << validation(truth));
  CHECK(validation(fit) <= validation(truth));
  // The packings' noise floor: the truth itself fits its worst test to
  // 3.9% of the peak (measured), the fit its worst to 4.0%.
  double worst = 0;
  for (const auto& t : truth["tests"]) worst = std::max(worst, t["rmse_relative"].get<double>());
  INFO("the truth's worst RMSE/peak " << worst);
  CHECK(worst > 0.005);  // the two packing sets do differ
  for (const auto& t : fit["tests"]) CHECK(t["rmse_relative"].get<double>() < 0.05);
}

TEST_CASE("the robustness reruns give the fit of the packing-mean curves", "[calibration][slow]") {
  // The packing mean over the calibration seed and robustness seed 2 must be
  // exactly the validation of a calibration that averages seeds 1 and 2.
  const SmallPlainCase c("calibration_packing_mean");
  const fs::path& dir = c.dir;
  const std::string base =
      "[calibration]\nscale = 4\nstrain = 0.05\nnoise_probes = 0\nstages = [\"validation\"]\n";
  const CalibrationSummary r =
      c.Run(base + "packing_seeds = [1]\nrobustness_seeds = [2]\n", "robust");
  const CalibrationSummary m =
      c.Run(base + "packing_seeds = [1, 2]\nrobustness_seeds = []\n", "mean");
  REQUIRE(r.packing_mean.size() == 2);
  CHECK(r.packing_mean_seeds == 2);
  REQUIRE(m.validation.size() == 2);
  CHECK(m.packing_mean.empty());
  for (size_t k = 0; k < 2; ++k) {
    CHECK(r.packing_mean[k].sigma3_kpa == m.validation[k].sigma3_kpa);
    CHECK(r.packing_mean[k].rmse_relative == m.validation[k].rmse_relative);
    CHECK(r.packing_mean[k].peak_sim_kpa == m.validation[k].peak_sim_kpa);
    // One packing's curve is not the mean's.
    CHECK(r.packing_mean[k].peak_sim_kpa != r.validation[k].peak_sim_kpa);
  }
  const auto j = nlohmann::json::parse(Slurp(dir / "robust" / "summary.json"));
  CHECK(j["packing_mean"]["packings"] == 2);
  CHECK(j["packing_mean"]["tests"].size() == 2);
  const std::string report = Slurp(dir / "robust" / "report.md");
  CHECK(report.find("Fit of the packing mean") != std::string::npos);
  // Not bridged: the next steps at the calibration's own scale.
  CHECK(report.find("demcal micro --params " + (dir / "robust" / "calibrated.toml").string() +
                    " --scale 4\n") != std::string::npos);
  CHECK(report.find("--fingerprint-scale") == std::string::npos);
}

TEST_CASE("a stage's own packing_seeds average its curves over those packings, and only its",
          "[calibration][slow]") {
  // The clay stage on seeds 1 and 2 must fit exactly the curves a
  // calibration averaging seeds 1 and 2 throughout fits, while the
  // validation after it stays on the calibration's one packing.
  const SmallPlainCase c("calibration_stage_packings");
  const std::string base =
      "[calibration]\nscale = 4\nstrain = 0.05\nnoise_probes = 0\nrobustness_seeds = []\n"
      "stages = [\"clay\", \"validation\"]\n";
  const std::string clay =
      "[stages.clay]\nfree = [\"clay.friction\"]\nglobal = \"none\"\nlocal = \"none\"\n";
  const CalibrationConfig staged = ParseCalibrationToml(
      base + "packing_seeds = [1]\n" + clay + "packing_seeds = [1, 2]\n", "s.toml");
  CHECK(staged.stage.at("clay").packing_seeds == std::vector<uint64_t>{1, 2});
  CHECK(staged.stage.at("validation").packing_seeds.empty());
  const CalibrationSummary s = c.Run(staged, "stage");
  const CalibrationSummary a = c.Run(base + "packing_seeds = [1, 2]\n" + clay, "all");
  const CalibrationSummary one = c.Run(base + "packing_seeds = [1]\n" + clay, "one");
  REQUIRE(s.stages.size() == 2);
  REQUIRE(a.stages.size() == 2);
  REQUIRE(one.stages.size() == 2);
  CHECK(s.stages[0].dem_runs == 4);  // two tests on two packings
  CHECK(s.stages[0].objective == a.stages[0].objective);
  CHECK(s.stages[0].objective != one.stages[0].objective);
  REQUIRE(s.validation.size() == 2);
  for (size_t k = 0; k < 2; ++k) {
    CHECK(s.validation[k].rmse_relative == one.validation[k].rmse_relative);
    CHECK(s.validation[k].rmse_relative != a.validation[k].rmse_relative);
  }
  // It keys the journal, so a journal without it is another configuration.
  CHECK(staged.Describe() != ParseCalibrationToml(base + clay, "n.toml").Describe());
  CHECK(DefaultCalibrationConfig().Describe().find("packings=") == std::string::npos);
  CHECK_THROWS_WITH(
      ParseCalibrationToml("[stages.validation]\npacking_seeds = [1, 2]\n", "v.toml"),
      Contains("stage validation sets packing_seeds") && Contains("robustness_seeds"));
  CHECK_THROWS_WITH(ParseCalibrationToml("[stages.clay]\npacking_seeds = [1.5]\n", "v.toml"),
                    Contains("packing_seeds must list whole, non-negative seeds"));
}

TEST_CASE("a resumed calibration replays a failed run as failed, and retry_failed runs it again",
          "[calibration][resume]") {
  const fs::path dir = Fresh("calibration_retry_failed");
  const std::string cache = (dir / "cache").string();
  const LabData lab = SmallPlainLab({100}, 0.02, cache);
  const TensileTarget target = ParseTensileCsv(SeedTensileCsv(), "t.csv");
  const CalibrationConfig c = ParseCalibrationToml(
      "[calibration]\nscale = 4\nstrain = 0.02\nnoise_probes = 0\nrobustness_seeds = []\n"
      "stages = [\"validation\"]\n",
      "v.toml");
  CalibrationRunOptions o;
  o.quiet = true;
  o.report = false;
  o.cache_dir = cache;
  o.out_dir = (dir / "out").string();
  const CalibrationSummary first = RunCalibration(c, lab, target, o);
  REQUIRE(first.validation.size() == 1);
  // Mark the journal's one run as failed, as a blow-up would have left it.
  const fs::path jp = dir / "out" / "journal.csv";
  std::string j = Slurp(jp);
  const size_t at = j.find(",triaxial,100,0,1,ok,");
  REQUIRE(at != std::string::npos);
  j.replace(j.find(",ok,", at), 4, ",failed,");
  std::ofstream(jp, std::ios::trunc) << j;
  o.resume = true;
  CHECK_THROWS_WITH(RunCalibration(c, lab, target, o), Contains("stage validation"));
  o.retry_failed = true;
  const CalibrationSummary retried = RunCalibration(c, lab, target, o);
  REQUIRE(retried.validation.size() == 1);
  CHECK(retried.dem_runs == 1);
  CHECK(retried.validation[0].rmse_relative == first.validation[0].rmse_relative);
  // Without --resume the flag is refused before any journal is opened (in a
  // fresh folder: no file is left behind).
  o.resume = false;
  o.out_dir = (dir / "no_resume").string();
  CHECK_THROWS_WITH(RunCalibration(c, lab, target, o),
                    Contains("--retry-failed") && Contains("--resume"));
  CHECK_FALSE(fs::exists(dir / "no_resume" / "journal.csv"));
  o.out_dir = (dir / "out").string();
  // The retried run is the journal's latest line for its key: a plain
  // --resume now serves it.
  o.resume = true;
  o.retry_failed = false;
  const CalibrationSummary again = RunCalibration(c, lab, target, o);
  CHECK(again.dem_runs == 0);
  CHECK(again.validation[0].rmse_relative == first.validation[0].rmse_relative);
}

TEST_CASE("a runner serves another journal's finished runs by key and copies them into its own",
          "[calibration][resume]") {
  const fs::path dir = Fresh("runner_import");
  const std::string cache = (dir / "cache").string();
  auto request = [](double sigma3) {
    DemRequest r;
    r.sigma3_kpa = sigma3;
    r.scale = 4;
    r.strain = 0.02;
    return r;
  };
  fs::create_directories(dir / "a");
  fs::create_directories(dir / "b");
  const std::string ja = (dir / "a" / "journal.csv").string();
  const std::string jb = (dir / "b" / "journal.csv").string();
  std::vector<DemResult> made;
  {
    DemRunner a(ja, "calibration config", false, cache, 1, 1);
    made = a.Run({request(100)});
    REQUIRE(made[0].ok);
    CHECK(a.stats().dem_runs == 1);
  }
  {
    // Another configuration (hash) may reuse them: a key stands for itself.
    DemRunner b(jb, "diagnosis config", false, cache, 1, 1);
    CHECK(b.ImportRuns(ja) == 1);
    // The diagnosis's requests take their packing from the calibrated clay,
    // the calibration's from its start values: the packing depends only on
    // porosity and density, so the runs are the same and so are the keys.
    DemRequest calibrated = request(100);
    calibrated.packing_clay.friction = 0.61;
    calibrated.packing_clay.effective_modulus = 1.05e8;
    REQUIRE(RunKey(calibrated) == RunKey(request(100)));
    DemRequest other_porosity = request(100);
    other_porosity.packing_clay.porosity = 0.40;
    CHECK(RunKey(other_porosity) != RunKey(request(100)));
    const std::vector<DemResult> got = b.Run({calibrated, request(50), request(100)});
    CHECK(b.stats().dem_runs == 1);  // only the 50 kPa run is made
    CHECK(b.stats().journal_hits == 2);
    CHECK(b.stats().imported_runs == 1);
    CHECK(b.stats().imported_run_time_s == made[0].wall_time_s);
    CHECK(got[0].value == made[0].value);
    CHECK(got[0].volumetric == made[0].volumetric);
    CHECK(got[2].value == made[0].value);
    CHECK(got[1].value != made[0].value);
  }
  {
    // The imported run is now in b's own journal: resuming b needs no import.
    DemRunner b(jb, "diagnosis config", true, cache, 1, 1);
    const std::vector<DemResult> got = b.Run({request(100), request(50)});
    CHECK(b.stats().dem_runs == 0);
    CHECK(got[0].value == made[0].value);
  }
  // A failed run is not taken; a file that is not a run journal is refused.
  std::string text = Slurp(ja);
  text.replace(text.find(",ok,"), 4, ",failed,");
  const fs::path failed = dir / "failed.csv";
  std::ofstream(failed) << text;
  const fs::path other = dir / "other.csv";
  std::ofstream(other) << "sigma3_kPa,layers\n100,0\n";
  {
    DemRunner c((dir / "c.csv").string(), "x", false, cache, 1, 1);
    CHECK(c.ImportRuns(failed.string()) == 0);
    CHECK_THROWS_WITH(c.ImportRuns(other.string()), Contains("not a demcal run journal"));
    CHECK_THROWS_WITH(c.ImportRuns((dir / "missing.csv").string()), Contains("cannot read"));
  }
}

TEST_CASE(
    "calibrate under mpirun: bit-identical to a local run, and a rank killed mid-batch loses "
    "nothing",
    "[calibration][mpi][resume][slow]") {
#ifndef DEMCAL_WITH_MPI
  WARN("demcal is built without MPI (optional): no rank runs are made");
#else
  // ~200 particles, 3% strain, two tests: seconds per calibration.
  const fs::path dir = Fresh("calibration_mpi");
  SyntheticLabOptions so;
  so.sigma3_kpa = {50, 200};
  so.layers = {0};
  so.seeds = {101};
  so.scale = 5;
  so.strain = 0.03;
  so.tensile = false;
  so.quiet = true;
  std::ofstream(dir / "lab.csv") << MakeSyntheticLab(ModelParameters{}, so).csv;
  std::ofstream(dir / "cal.toml") << R"([calibration]
scale = 5
strain = 0.03
packing_seeds = [1]
robustness_seeds = []
stages = ["clay"]
[stages.clay]
free = ["clay.friction", "clay.effective_modulus"]
global = "none"
local = "ceres"
ceres_iterations = 2
derivative_step = 0.05
)";
  const std::string bin = DEMCAL_BINARY;
  const std::string args = " calibrate --quiet --no-plots --lab " + (dir / "lab.csv").string() +
                           " --config " + (dir / "cal.toml").string() + " --out ";
  const std::string mpirun = "mpirun --allow-run-as-root --oversubscribe -np 3 ";
  REQUIRE(Shell(bin + args + (dir / "local").string()) == 0);
  REQUIRE(Shell(mpirun + bin + args + (dir / "mpi").string() + " > /dev/null 2>&1") == 0);
  CHECK(Slurp(dir / "mpi" / "calibrated.toml") == Slurp(dir / "local" / "calibrated.toml"));
  CHECK(Slurp(dir / "mpi" / "history.csv") == Slurp(dir / "local" / "history.csv"));
  // The same runs journaled (in another order; wall times differ).
  auto runs = [&](const fs::path& p) {
    std::ifstream in(p);
    std::vector<std::string> keys;
    std::string line;
    while (std::getline(in, line))
      if (!line.empty() && line[0] != '#') keys.push_back(line.substr(0, line.find(',')));
    std::sort(keys.begin(), keys.end());
    return keys;
  };
  const auto local_runs = runs(dir / "local" / "journal.csv");
  CHECK(local_runs.size() > 10);
  CHECK(runs(dir / "mpi" / "journal.csv") == local_runs);
  // Rank 2 dies after three runs: the job ends with a message, the journal
  // keeps what finished, and --resume completes it to the same result with
  // no run made twice.
  const int rc = Shell("DEMCAL_FAULT_KILL_RANK=2 DEMCAL_FAULT_AFTER_RUNS=3 " + mpirun +
                       "-x DEMCAL_FAULT_KILL_RANK -x DEMCAL_FAULT_AFTER_RUNS " + bin + args +
                       (dir / "killed").string() + " > " + (dir / "kill.txt").string() + " 2>&1");
  CHECK(rc != 0);
  // mpirun names the dead rank. Rank 0's own word on SIGTERM ("--resume to
  // go on") reaches the output only if mpirun still forwards it: mpirun
  // SIGKILLs the job a second later and stops forwarding output, and under
  // load (CI beside a study) it was lost on 1 run in 8. The instruction
  // that cannot be lost is the next start's: the same command without
  // --resume refuses, naming the journal and --resume.
  const std::string killed_says = Slurp(dir / "kill.txt");
  CHECK_THAT(killed_says, Contains("rank 2") && Contains("signal 9"));
  if (killed_says.find("--resume to go on") == std::string::npos)
    WARN("mpirun did not forward rank 0's stop message this time");
  const auto partial = runs(dir / "killed" / "journal.csv");
  CHECK(partial.size() >= 3);
  CHECK(partial.size() < local_runs.size());
  CHECK(Shell(mpirun + bin + args + (dir / "killed").string() + " > " +
              (dir / "again.txt").string() + " 2>&1") != 0);
  CHECK_THAT(Slurp(dir / "again.txt"),
             Contains("a journal already exists at") && Contains("pass --resume to continue it"));
  CHECK(runs(dir / "killed" / "journal.csv") == partial);  // nothing run, nothing lost
  REQUIRE(Shell(mpirun + bin + args + (dir / "killed").string() + " --resume > /dev/null 2>&1") ==
          0);
  CHECK(Slurp(dir / "killed" / "calibrated.toml") == Slurp(dir / "local" / "calibrated.toml"));
  CHECK(runs(dir / "killed" / "journal.csv") == local_runs);
#endif
}
