// Importing recordings as labs and other codes write them (tests/data/lab),
// demcal's own output read back by its own commands, and the specimen checks
// that refuse a "specimen" that is not one.
#include <catch2/catch.hpp>
#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>
#include <random>

#include "kernel/micro_parameters.h"
#include "kernel/specimen.h"
#include "kernel/triaxial_protocol.h"
#include "objectives/lab_import.h"
#include "objectives/mohr_coulomb.h"
#include "runs/files/lab_files.h"
#include "runs/files/params_file.h"
#include "test_files.h"

using namespace demcal;
using Catch::Matchers::Contains;
using demcal::testing::Fresh;
using demcal::testing::Shell;
using demcal::testing::Slurp;

namespace {
namespace fs = std::filesystem;

std::string DataFile(const std::string& name) {
  return std::string(DEMCAL_TEST_DATA) + "/lab/" + name;
}

LabData Import(const std::string& name, const LabImportOptions& o = {}) {
  return ParseLabCsv(Slurp(DataFile(name)), name, o);
}

// The one warning that holds `what`, or "" (and the test fails on it).
std::string WarningWith(const LabData& lab, const std::string& what) {
  for (const auto& w : lab.warnings)
    if (w.find(what) != std::string::npos) return w;
  return "";
}

// A calibration that only reruns the tests: ~400 particles to 1% strain.
const char* kValidationOnly =
    "[calibration]\nscale = 4\nstrain = 0.01\nnoise_probes = 0\nrobustness_seeds = []\n"
    "stages = [\"validation\"]\n";

// The curve the files were made from (tests/data/lab/README.md).
double Hyperbola(double e) { return e > 0 ? e / (0.0002 + e / 130.0) : 0.0; }
}  // namespace

TEST_CASE("messy lab files: each imported with the warning that says what was done",
          "[lab][inputs]") {
  SECTION("a load cell zeroed with a small offset: kept as recorded, or subtracted") {
    const LabData d = Import("01_load_cell_offset.csv");
    CHECK_THAT(WarningWith(d, "q below zero"),
               Contains("1 reading") && Contains("-0.4 kPa") && Contains("kept as recorded"));
    CHECK(d.tests[0].deviator_stress_kpa[0] == Approx(-0.4));
    LabImportOptions o;
    o.q_offset = QOffset::kSubtract;
    const LabData s = Import("01_load_cell_offset.csv", o);
    CHECK_THAT(WarningWith(s, "subtracted"), Contains("-0.4 kPa"));
    CHECK(s.tests[0].deviator_stress_kpa[0] == 0);
    CHECK(s.tests[0].deviator_stress_kpa[5] == Approx(Hyperbola(0.015)).epsilon(1e-5));
    CHECK(WarningWith(s, "q below zero").empty());
  }
  SECTION("strain in percent, detected by its range") {
    const LabData d = Import("02_percent_strain.csv");
    CHECK_THAT(WarningWith(d, "percent"), Contains("reaches 15") && Contains("0.15"));
    CHECK(d.tests[0].axial_strain.back() == Approx(0.15));
  }
  SECTION("extra columns are ignored and named") {
    const LabData d = Import("03_extra_columns.csv");
    CHECK_THAT(WarningWith(d, "ignored"),
               Contains("time_s") && Contains("cell_pressure_kPa") && Contains("back_pressure"));
    CHECK(d.tests[0].deviator_stress_kpa[4] == Approx(Hyperbola(0.01)).epsilon(1e-5));
  }
  SECTION("Windows line endings") {
    const LabData d = Import("04_crlf.csv");
    CHECK_THAT(WarningWith(d, "CRLF"), Contains("read as plain text"));
    CHECK(d.tests[0].axial_strain.size() == 14);
  }
  SECTION("';' separated cells with decimal commas") {
    const LabData d = Import("05_decimal_comma.csv");
    CHECK_THAT(WarningWith(d, "decimal commas"), Contains("';'"));
    CHECK(d.tests[0].axial_strain[1] == Approx(0.0025));
    CHECK(d.tests[0].deviator_stress_kpa.back() == Approx(Hyperbola(0.15)).epsilon(1e-4));
  }
  SECTION("rows out of strain order are sorted") {
    const LabData d = Import("06_unsorted_strains.csv");
    CHECK_THAT(WarningWith(d, "not in strain order"), Contains("sorted"));
    const auto& e = d.tests[0].axial_strain;
    CHECK(std::is_sorted(e.begin(), e.end()));
    for (size_t i = 0; i < e.size(); ++i)
      CHECK(d.tests[0].deviator_stress_kpa[i] == Approx(Hyperbola(e[i])).epsilon(1e-5));
  }
  SECTION("a file without a sigma3 column: refused, or read with the sigma3 given") {
    CHECK_THROWS_WITH(Import("07_no_sigma3_column.csv"), Contains("07_no_sigma3_column.csv:1") &&
                                                             Contains("no sigma3_kPa column") &&
                                                             Contains("--sigma3"));
    LabImportOptions o;
    o.sigma3_kpa = 100;
    const LabData d = Import("07_no_sigma3_column.csv", o);
    CHECK(d.tests[0].sigma3_kpa == 100);
    CHECK(d.tests[0].layers == 0);
    CHECK_THAT(WarningWith(d, "no sigma3_kPa column"), Contains("100 kPa"));
    CHECK_THAT(WarningWith(d, "no layers column"), Contains("plain soil"));
    o.layers = 2;
    const LabData two = Import("07_no_sigma3_column.csv", o);
    CHECK(two.tests[0].layers == 2);
    CHECK(WarningWith(two, "no layers column").empty());
    // A '# sigma3_kPa:' line says it too.
    const LabData meta = ParseLabCsv(
        "# sigma3_kPa: 50\n# layers: 1\n" + Slurp(DataFile("07_no_sigma3_column.csv")), "meta.csv");
    CHECK(meta.tests[0].sigma3_kpa == 50);
    CHECK(meta.tests[0].layers == 1);
  }
  SECTION("a rig's headers with units: refused unmapped, converted when mapped") {
    CHECK_THROWS_WITH(Import("08_headers_with_units.csv"),
                      Contains("missing column 'axial_strain'") && Contains("'Axial strain (%)'") &&
                          Contains("--columns"));
    LabImportOptions o;
    o.columns = ParseColumnMap(
        "axial_strain=Axial strain (%),deviator_stress_kPa=Deviator stress (MPa),"
        "sigma3=Cell pressure (kPa)");
    const LabData d = Import("08_headers_with_units.csv", o);
    CHECK(d.tests[0].sigma3_kpa == 100);
    CHECK(d.tests[0].axial_strain.back() == Approx(0.15));
    CHECK(d.tests[0].deviator_stress_kpa.back() == Approx(Hyperbola(0.15)).epsilon(1e-5));
    CHECK(WarningWith(d, "percent").empty());  // named, not guessed
  }
  SECTION("repeated strains are merged, their readings averaged") {
    const LabData d = Import("09_repeated_strains.csv");
    CHECK_THAT(WarningWith(d, "repeat"), Contains("2 rows") && Contains("averaged"));
    REQUIRE(d.tests[0].axial_strain.size() == 14);
    CHECK(d.tests[0].deviator_stress_kpa[4] == Approx(Hyperbola(0.01) + 0.3).epsilon(1e-5));
  }
  SECTION("a first reading after zero strain") {
    const LabData d = Import("10_first_row_not_zero.csv");
    CHECK_THAT(WarningWith(d, "first reading"),
               Contains("0.2%") && Contains("compared from there"));
    CHECK(d.tests[0].axial_strain[0] == Approx(0.002));
  }
  SECTION("Excel's CSV UTF-8: a byte-order mark, quoted headers, CRLF, two tests") {
    const LabData d = Import("11_excel_bom_quoted.csv");
    REQUIRE(d.tests.size() == 2);
    CHECK(d.Find(200, 1) != nullptr);
    CHECK_THAT(WarningWith(d, "CRLF"), Contains("byte-order mark"));
  }
}

TEST_CASE("messy lab files: what cannot be read safely is refused with its line and the fix",
          "[lab][inputs]") {
  CHECK_THROWS_WITH(Import("12_sign_error.csv"), Contains("12_sign_error.csv:2") &&
                                                     Contains("never positive") &&
                                                     Contains("flip"));
  CHECK_THROWS_WITH(Import("13_unload_reload_loop.csv"), Contains("13_unload_reload_loop.csv:6") &&
                                                             Contains("unload-reload") &&
                                                             Contains("loading branch"));
  // -30 kPa in the middle of a 100 kPa test: beyond any offset.
  CHECK_THROWS_WITH(Import("14_large_negative_q.csv"),
                    Contains("14_large_negative_q.csv:8") && Contains("-30") &&
                        Contains("beyond the tolerance") && Contains("--q-tolerance"));
  // A stated tolerance that covers it reads it (as an offset, warned).
  LabImportOptions o;
  o.negative_q_tolerance_kpa = 40;
  CHECK_THAT(WarningWith(Import("14_large_negative_q.csv", o), "q below zero"),
             Contains("as given"));
  // Column maps that do not fit.
  CHECK_THROWS_WITH(ParseColumnMap("strain=Axial strain"), Contains("unknown column 'strain'"));
  CHECK_THROWS_WITH(ParseColumnMap("axial_strain"), Contains("NAME=HEADER"));
  o = {};
  o.columns = {{"axial_strain", "Strain"}};
  CHECK_THROWS_WITH(Import("08_headers_with_units.csv", o),
                    Contains("maps axial_strain to 'Strain'") && Contains("'Axial strain (%)'"));
  o.columns = {{"deviator_stress_kPa", "Axial strain (%)"}};
  CHECK_THROWS_WITH(Import("08_headers_with_units.csv", o),
                    Contains("'%' is not a unit of deviator_stress_kPa") && Contains("kPa"));
}

TEST_CASE("a recording's noise s.d. from its own scatter, and the tolerance it sets", "[lab]") {
  std::mt19937_64 rng(7);
  std::normal_distribution<double> n(0, 1);
  std::vector<double> e, q;
  double x = 0;
  for (int i = 0; i < 400; ++i) {
    x += 0.0002 + 0.0003 * (i % 3);  // uneven spacing
    e.push_back(x);
    q.push_back(Hyperbola(x) + 0.8 * n(rng));
  }
  CHECK(RecordingNoiseSd(e, q) == Approx(0.8).epsilon(0.1));
  for (size_t i = 0; i < q.size(); ++i) q[i] = 3 * e[i] + 1;
  CHECK(RecordingNoiseSd(e, q) == Approx(0).margin(1e-9));  // a straight line has none
  // Noise of 2 kPa on a 100 kPa test at sigma3 = 20 kPa: 3 s.d. (6 kPa) is
  // the tolerance, so -4 kPa at the start is an offset, -8 kPa is not.
  auto file = [&](double q0) {
    std::string s = "sigma3_kPa,layers,axial_strain,deviator_stress_kPa\n";
    std::mt19937_64 r(3);
    for (int i = 0; i < 200; ++i) {
      const double ei = 0.15 * i / 199;
      const double qi = i == 0 ? q0 : Hyperbola(ei) * 100 / 130 + 2 * n(r);
      s += "20,0," + std::to_string(ei) + "," + std::to_string(qi) + "\n";
    }
    return s;
  };
  const LabData ok = ParseLabCsv(file(-4), "noisy.csv");
  CHECK_THAT(WarningWith(ok, "q below zero"), Contains("-4 kPa") && Contains("3 x its noise"));
  CHECK_THROWS_WITH(ParseLabCsv(file(-8), "noisy.csv"), Contains("noisy.csv:2"));
}

TEST_CASE("lab files: several merged, sigma3 per file, a test given twice refused",
          "[lab][inputs]") {
  LabFiles f;
  f.paths = {DataFile("07_no_sigma3_column.csv"), DataFile("07_no_sigma3_column.csv")};
  f.sigma3_kpa = {50, 200};
  const LabData lab = LoadLabData(f);
  REQUIRE(lab.tests.size() == 2);
  CHECK(lab.tests[1].sigma3_kpa == 200);
  CHECK_THAT(lab.source, Contains(" + "));
  f.sigma3_kpa = {100};
  CHECK_THROWS_WITH(LoadLabData(f),
                    Contains("sigma3 = 100 kPa") && Contains("give each test once"));
  f.sigma3_kpa = {50, 100, 200};
  CHECK_THROWS_WITH(LoadLabData(f), Contains("3 values for 2 --lab files"));
  // The journal identity: one file with default options is its bytes, as
  // before; options are part of it.
  LabFiles one;
  one.paths = {DataFile("04_crlf.csv")};
  CHECK(LabDataIdentity(one) == Slurp(DataFile("04_crlf.csv")));
  LabFiles tol = one;
  tol.import.negative_q_tolerance_kpa = 1;
  CHECK(LabDataIdentity(tol) != LabDataIdentity(one));
}

TEST_CASE("analyze-lab does what one test allows and says what it skipped", "[lab]") {
  const fs::path dir = Fresh("analyze_partial");
  const std::string cmd = std::string(DEMCAL_BINARY) + " analyze-lab --lab " +
                          DataFile("07_no_sigma3_column.csv") + " --sigma3 100 --no-plots --out " +
                          (dir / "out").string() + " > " + (dir / "log.txt").string() + " 2>&1";
  REQUIRE(Shell(cmd) == 0);
  const auto j = nlohmann::json::parse(Slurp(dir / "out" / "summary.json"));
  REQUIRE(j["duncan_chang"].size() == 1);
  CHECK(j["duncan_chang"][0]["a"].get<double>() > 0);  // per test
  CHECK(j["duncan_chang"][0]["K"].is_null());          // needs two sigma3
  CHECK(j["mohr_coulomb"][0]["phi_deg"].is_null());
  std::string skipped;
  for (const auto& s : j["skipped"]) skipped += s.get<std::string>() + "\n";
  CHECK_THAT(skipped,
             Contains("K, n") && Contains("Mohr-Coulomb envelope") && Contains("reinforcement R"));
  CHECK_THAT(Slurp(dir / "log.txt"), Contains("not computed:"));
  // Reinforced tests at one sigma3 with their plain partner: R, but no
  // equivalent confinement (that needs the plain envelope).
  const std::string two =
      "sigma3_kPa,layers,axial_strain,deviator_stress_kPa\n"
      "100,0,0,0\n100,0,0.05,50\n100,0,0.1,80\n"
      "100,2,0,0\n100,2,0.05,70\n100,2,0.1,120\n";
  std::vector<std::string> notes;
  const LabData lab = ParseLabCsv(two, "two.csv");
  const auto mc = FitMohrCoulomb(lab, &notes);
  const auto rr = ReinforcementEffect(lab, mc, 0.125, &notes);
  REQUIRE(rr.size() == 2);
  CHECK(rr[1].r == Approx(1.5));
  CHECK(std::isnan(rr[1].delta_sigma3_kpa));
  REQUIRE(notes.size() == 3);  // the plain and the 2-layer envelope, delta sigma3
  CHECK_THAT(notes[2], Contains("equivalent confinement"));
}

TEST_CASE(
    "round trip: every curve demcal triaxial and synthetic-lab write is accepted by "
    "calibrate --lab, and fitted back",
    "[lab][calibration][slow]") {
  // 12 specimens (3 sigma3 x 0-3 layers) at ~400 particles to 1% strain; the
  // calibration's validation reruns them on the same packing (seed 1), so
  // the fit is the sampling of the curve only.
  const fs::path dir = Fresh("lab_round_trip");
  const std::string bin = DEMCAL_BINARY, cache = " --cache " + (dir / "cache").string();
  std::string labs;
  for (int s3 : {50, 100, 200})
    for (int l = 0; l <= 3; ++l) {
      const fs::path out = dir / ("t" + std::to_string(s3) + "_" + std::to_string(l));
      REQUIRE(Shell(bin + " triaxial --sigma3 " + std::to_string(s3) + " --layers " +
                    std::to_string(l) + " --scale 4 --strain 0.01 --quiet --no-plots" + cache +
                    " --out " + out.string() + " > /dev/null") == 0);
      labs += " --lab " + (out / "curve.csv").string();
    }
  for (const char* noise : {"0", "1"})
    REQUIRE(Shell(bin +
                  " synthetic-lab --sigma3 50,100,200 --layers 0,1,2,3 --scale 4 --strain 0.01 "
                  "--noise " +
                  noise + cache + " --out " +
                  (dir / ("syn" + std::string(noise) + ".csv")).string() + " > /dev/null 2>&1") ==
            0);
  std::ofstream(dir / "val.toml") << kValidationOnly;
  auto calibrate = [&](const std::string& lab, const std::string& out) {
    return Shell(bin + " calibrate" + lab + " --config " + (dir / "val.toml").string() + cache +
                 " --out " + (dir / out).string() + " --no-plots --quiet > " +
                 (dir / (out + ".log")).string() + " 2>&1");
  };
  REQUIRE(calibrate(labs, "cal_triaxial") == 0);
  const auto j = nlohmann::json::parse(Slurp(dir / "cal_triaxial" / "summary.json"));
  REQUIRE(j["tests"].size() == 12);
  for (const auto& t : j["tests"]) {
    INFO(t.dump());
    CHECK(t["rmse_relative"].get<double>() < 0.01);
  }
  // demcal's curve.csv starts a fraction of a kPa below zero: said, not refused.
  std::string warned;
  for (const auto& w : j["lab_warnings"]) warned += w.get<std::string>() + "\n";
  CHECK_THAT(warned, Contains("q below zero") && Contains("kept as recorded"));
  for (const char* noise : {"0", "1"}) {
    INFO(noise);
    REQUIRE(calibrate(" --lab " + (dir / ("syn" + std::string(noise) + ".csv")).string(),
                      std::string("cal_syn") + noise) == 0);
    const auto k =
        nlohmann::json::parse(Slurp(dir / ("cal_syn" + std::string(noise)) / "summary.json"));
    CHECK(k["tests"].size() == 12);
  }
}

TEST_CASE("the import's warnings are in the calibration report", "[lab][calibration]") {
  const fs::path dir = Fresh("lab_report");
  const std::string bin = DEMCAL_BINARY, cache = " --cache " + (dir / "cache").string();
  REQUIRE(Shell(bin + " triaxial --sigma3 100 --scale 4 --strain 0.01 --quiet --no-plots" + cache +
                " --out " + (dir / "t").string() + " > /dev/null") == 0);
  // The rig's export: percent strain, no sigma3 column, Windows line endings.
  std::string text = "axial_strain,deviator_stress_kPa\r\n";
  const LabData own = ParseLabCsv(Slurp(dir / "t" / "curve.csv"), "curve.csv");
  const TriaxialRecord& t = own.tests[0];
  for (size_t i = 0; i < t.axial_strain.size(); ++i)
    text += std::to_string(100 * t.axial_strain[i]) + "," +
            std::to_string(t.deviator_stress_kpa[i]) + "\r\n";
  std::ofstream(dir / "rig.csv", std::ios::binary) << text;
  std::ofstream(dir / "val.toml") << kValidationOnly;
  const std::string cmd = bin + " calibrate --lab " + (dir / "rig.csv").string() +
                          " --sigma3 100 --config " + (dir / "val.toml").string() + cache +
                          " --out " + (dir / "cal").string() + " > " + (dir / "log.txt").string() +
                          " 2>&1";
  REQUIRE(Shell(cmd) == 0);
  const std::string report = Slurp(dir / "cal" / "report.md");
  for (const char* w : {"read as percent", "CRLF", "no sigma3_kPa column"}) {
    INFO(w);
    CHECK_THAT(report, Contains(w));
    CHECK_THAT(Slurp(dir / "log.txt"), Contains(w));  // and on stderr
  }
  // Without --sigma3 it is refused before any run, with the fix.
  CHECK(Shell(bin + " calibrate --lab " + (dir / "rig.csv").string() + " --out " +
              (dir / "cal2").string() + " > " + (dir / "log2.txt").string() + " 2>&1") != 0);
  CHECK_THAT(Slurp(dir / "log2.txt"), Contains("--sigma3 KPA"));
}

TEST_CASE("specimens that are not specimens are refused before they run", "[inputs][packing]") {
  std::string err;
  // Porosity 0.95 made a 37-particle "specimen" without a word.
  ModelParameters p;
  p.clay.porosity = 0.95;
  CHECK_FALSE(p.clay.IsValid(&err));
  CHECK_THAT(err, Contains("porosity") && Contains("0.55"));
  CHECK_THROWS_WITH(ParseParamsToml("[clay]\nporosity = 0.95\n", "p.toml"),
                    Contains("p.toml") && Contains("porosity"));
  PackingOptions o;
  o.porosity = 0.95;
  CHECK_FALSE(o.IsValid(&err));
  CHECK_THAT(err, Contains("packing generator reaches") && Contains("0.36-0.41"));
  o.porosity = 0.2;
  CHECK_FALSE(o.IsValid(&err));
  // Too few particles across the diameter: scale 6 puts 2.9 of the largest
  // across the 61.8 mm specimen (it was run).
  o = PackingOptions{};
  o.geometry.scale = 6;
  CHECK_FALSE(o.IsValid(&err));
  CHECK_THAT(err, Contains("2.86") && Contains("below the limit 3"));
  // Admissible but coarser than a lab specimen: warned, with the figure.
  o.geometry.scale = 4;
  CHECK(o.IsValid(&err));
  REQUIRE(o.Warnings().size() == 1);
  CHECK_THAT(o.Warnings()[0], Contains("4.29") && Contains("ASTM D4767"));
  o.geometry.scale = 2;
  CHECK(o.Warnings().empty());
  o.porosity = 0.52;
  CHECK_THAT(o.Warnings().at(0), Contains("shrinks"));
}

TEST_CASE("a test whose time step makes it take days is refused before it runs",
          "[inputs][triaxial]") {
  PackingOptions po;
  po.geometry.scale = 4;
  po.seed = 3;
  const Packing pk = GeneratePacking(po);
  TriaxialOptions o;
  o.axial_strain = 0.05;
  o.snapshot_strains = {};
  o.system.timestep = 1e-10;  // 9e8 steps of 411 particles
  CHECK_THROWS_WITH(
      RunTriaxial(pk, SingleMaterialModel(MicroParameters{}), o),
      Contains("particle-steps") && Contains("over the limit") && Contains("--timestep"));
  // The limit is the user's: lowered under a short test's ~1e5
  // particle-steps, it refuses that one too.
  o.system.timestep = 0;
  o.axial_strain = 0.002;
  o.max_particle_steps = 1e4;
  CHECK_THROWS_WITH(RunTriaxial(pk, SingleMaterialModel(MicroParameters{}), o),
                    Contains("over the limit of 1e+04"));
}
