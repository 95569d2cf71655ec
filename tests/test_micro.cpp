// Measuring spheres, VTK output and the micro report.
#include <catch2/catch.hpp>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <regex>
#include <sstream>

#include "kernel/measuring_sphere.h"
#include "kernel/specimen.h"
#include "runs/jobs/micro_study.h"
#include "test_files.h"
#include "test_helpers.h"

using namespace demcal;

TEST_CASE("sphere intersection volume against Monte Carlo and limits", "[micro]") {
  CHECK(SphereIntersectionVolume(1, 1, 2.5) == 0.0);
  CHECK(SphereIntersectionVolume(2, 0.5, 1.0) == Approx(4.0 / 3.0 * M_PI * 0.125));
  SplitMix64 rng(9);
  for (const auto& [a, b, d] : {std::tuple{1.0, 1.0, 1.0}, {1.0, 0.4, 1.2}, {0.7, 1.3, 1.5}}) {
    // Sample the smaller sphere's bounding cube.
    const double r = std::min(a, b);
    const double cx = a < b ? 0.0 : d;  // centre of the smaller sphere on the x axis
    long inside = 0;
    const long n = 2000000;
    for (long k = 0; k < n; ++k) {
      const double x = cx + r * (2 * rng.Uniform() - 1), y = r * (2 * rng.Uniform() - 1),
                   z = r * (2 * rng.Uniform() - 1);
      const bool in_a = x * x + y * y + z * z < a * a;
      const bool in_b = (x - d) * (x - d) + y * y + z * z < b * b;
      inside += in_a && in_b;
    }
    const double mc = 8 * r * r * r * static_cast<double>(inside) / n;
    CHECK(SphereIntersectionVolume(a, b, d) == Approx(mc).epsilon(0.01));
  }
}

TEST_CASE("porosity of a simple cubic lattice is 1 - pi/6", "[micro]") {
  const double r = 1e-3;
  ParticleData p;
  for (int i = -12; i <= 12; ++i)
    for (int j = -12; j <= 12; ++j)
      for (int k = -12; k <= 12; ++k) p.Add(2 * r * i, 2 * r * j, 0.05 + 2 * r * k, r, 2650);
  CylinderCell c = testing::FarWalls();
  c.bottom.position = 0;
  c.top.position = 0.1;
  DemSystem s(std::move(p), SingleMaterialModel(MicroParameters{}), c, SystemOptions{});
  s.Refresh();
  MeasuringSphereSpec m;
  m.height_fraction = 0.5;
  m.radius = 10 * r;
  const auto out = MeasureSpheres(s, {m});
  CHECK(out[0].porosity == Approx(1 - M_PI / 6).margin(0.01));
}

TEST_CASE("coordination number of a hand-built cluster", "[micro]") {
  // A centre sphere touching six neighbours (slight overlap), octahedrally.
  const double r = 1e-3, d = 2 * r - 1e-7;
  ParticleData p;
  p.Add(0, 0, 0.05, r, 2650);
  const double dirs[6][3] = {{1, 0, 0}, {-1, 0, 0}, {0, 1, 0}, {0, -1, 0}, {0, 0, 1}, {0, 0, -1}};
  for (const auto& v : dirs) p.Add(d * v[0], d * v[1], 0.05 + d * v[2], r, 2650);
  for (size_t i = 0; i < p.size(); ++i) p.fixed[i] = 1;
  CylinderCell c = testing::FarWalls();
  c.bottom.position = 0;
  c.top.position = 0.1;
  DemSystem s(std::move(p), SingleMaterialModel(MicroParameters{}), c, SystemOptions{});
  s.Step();
  MeasuringSphereSpec centre;
  centre.height_fraction = 0.5;
  centre.radius = 0.5 * r;  // only the centre particle's centre inside
  MeasuringSphereSpec all = centre;
  all.radius = 3 * r;  // every centre inside
  const auto out = MeasureSpheres(s, {centre, all});
  CHECK(out[0].particles == 1);
  CHECK(out[0].coordination == 6.0);
  CHECK(out[1].particles == 7);
  CHECK(out[1].coordination == Approx(12.0 / 7.0));  // C_n = 2 N_c / N_b
}

namespace {
MicroOptions SmallMicro(const std::string& dir, double scale,
                        std::vector<std::pair<double, int>> cases) {
  MicroOptions o;
  o.out_dir = dir;
  o.scale = scale;
  o.threads = 2;
  o.quiet = true;
  o.cases = std::move(cases);
  return o;
}
}  // namespace

TEST_CASE("demcal micro writes force-chain pictures, sphere series and valid VTK",
          "[micro][output]") {
  namespace fs = std::filesystem;
  const fs::path dir = demcal::testing::Fresh("micro");
  const MicroOptions o = SmallMicro(dir.string(), 4, {{100, 0}, {100, 3}});
  RunMicroStudy(ModelParameters{}, o);
  for (const char* png : {"chains_100kPa_L0.png", "chains_100kPa_L3.png", "porosity_sphere1.png",
                          "coordination_sphere4.png", "displacement_100kPa_L3.png"}) {
    INFO(png);
    REQUIRE(fs::exists(dir / png));
    CHECK(fs::file_size(dir / png) > 5000);
  }
  std::ifstream rep(dir / "report.md");
  std::stringstream ss;
  ss << rep.rdbuf();
  CHECK_THAT(ss.str(), Catch::Matchers::Contains("porosity fluctuation"));
  // VTK: counts in the header match the data, and an XML parser accepts it.
  for (const char* f : {"s100_L3/particles_15.0pct.vtp", "s100_L3/contacts_15.0pct.vtp"}) {
    INFO(f);
    std::ifstream in(dir / f);
    std::stringstream t;
    t << in.rdbuf();
    const std::string text = t.str();
    std::smatch m;
    REQUIRE(std::regex_search(text, m, std::regex("NumberOfPoints=\"(\\d+)\"")));
    const long points = std::stol(m[1]);
    CHECK(points > 300);
    // (libstdc++'s regex recurses per character: find the block by hand.)
    const std::string open = "Name=\"Points\" NumberOfComponents=\"3\" format=\"ascii\">\n";
    const size_t b = text.find(open);
    REQUIRE(b != std::string::npos);
    const size_t e = text.find("</DataArray>", b);
    const std::string block = text.substr(b + open.size(), e - b - open.size());
    CHECK(static_cast<long>(std::count(block.begin(), block.end(), '\n')) == points);
    CHECK(text.find("</VTKFile>") != std::string::npos);
    const std::string py =
        "python3 -c \"import xml.dom.minidom,sys; "
        "xml.dom.minidom.parse(sys.argv[1])\" " +
        (dir / f).string();
    CHECK(std::system(py.c_str()) == 0);
  }
}

TEST_CASE("demcal micro --resume keeps the finished cases, reruns a cut one, same report",
          "[micro][output]") {
  namespace fs = std::filesystem;
  const fs::path dir = demcal::testing::Fresh("micro_resume");
  MicroOptions o = SmallMicro(dir.string(), 5, {{100, 0}, {100, 1}});
  auto report = [&] {
    std::ifstream in(dir / "report.md");
    std::stringstream ss;
    ss << in.rdbuf();
    return ss.str();
  };
  const MicroSummary first = RunMicroStudy(ModelParameters{}, o);
  CHECK(first.cases_run == 2);
  CHECK(first.cases_resumed == 0);
  const std::string before = report();
  REQUIRE(before.find("| plain, 100 kPa |") != std::string::npos);

  // Both read back: every figure of the report from the files, bit for bit.
  o.resume = true;
  const MicroSummary again = RunMicroStudy(ModelParameters{}, o);
  CHECK(again.cases_run == 0);
  CHECK(again.cases_resumed == 2);
  CHECK(report() == before);

  // Cut while the second case was writing: its run.h5 never got its name.
  fs::rename(dir / "s100_L1" / "run.h5", dir / "s100_L1" / "run.h5.part");
  const MicroSummary cut = RunMicroStudy(ModelParameters{}, o);
  CHECK(cut.cases_run == 1);
  CHECK(cut.cases_resumed == 1);
  CHECK(report() == before);
  CHECK_FALSE(fs::exists(dir / "s100_L1" / "run.h5.part"));

  // Other settings or other parameters: refused, naming the case's file.
  MicroOptions other = o;
  other.seed = 2;
  CHECK_THROWS_WITH(RunMicroStudy(ModelParameters{}, other),
                    Catch::Matchers::Contains("s100_L0/run.h5 was run with settings") &&
                        Catch::Matchers::Contains("seed=1") &&
                        Catch::Matchers::Contains("remove its folder"));
  ModelParameters stronger;
  stronger.clay.friction *= 1.1;
  CHECK_THROWS_WITH(RunMicroStudy(stronger, o), Catch::Matchers::Contains("other --params"));
  // The loading protocol is a setting: the calibration's target-scale
  // ramp by default, and a run with an abrupt start is not resumed as one.
  CHECK(o.loading_ramp_strain == 0.002);
  CHECK_THAT(before, Catch::Matchers::Contains("start from rest over 0.2% strain"));
  other = o;
  other.loading_ramp_strain = 0;
  CHECK_THROWS_WITH(RunMicroStudy(ModelParameters{}, other),
                    Catch::Matchers::Contains("loading_ramp=0.002") &&
                        Catch::Matchers::Contains("(now") &&
                        Catch::Matchers::Contains("loading_ramp=0 "));
}

TEST_CASE("demcal micro refuses a loading ramp or inertial number it cannot run", "[micro]") {
  MicroOptions o;
  o.out_dir = demcal::testing::Fresh("micro_bad").string();
  o.loading_ramp_strain = 0.1;  // over half of the 15% strain
  CHECK_THROWS_WITH(RunMicroStudy(ModelParameters{}, o),
                    Catch::Matchers::Contains("--loading-ramp 0.1") &&
                        Catch::Matchers::Contains("half of --strain 0.15"));
  o.loading_ramp_strain = 0.002;
  o.inertial_number = 0;
  CHECK_THROWS_WITH(RunMicroStudy(ModelParameters{}, o),
                    Catch::Matchers::Contains("--inertial-number 0"));
}
