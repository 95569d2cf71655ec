// `demcal analyze-lab` writes its tables and figures.
#include <catch2/catch.hpp>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "runs/files/lab_files.h"
#include "runs/jobs/lab_analysis.h"
#include "test_files.h"

using namespace demcal;

TEST_CASE("analyze-lab on the embedded data writes tables and PNG/SVG figures", "[lab][output]") {
  const std::string dir = demcal::testing::Fresh("analyze_lab").string();
  const LabData lab = LoadLabData("");
  const auto j = AnalyzeLab(lab, dir, true);
  CHECK(j["tests"] == 12);
  std::ifstream dc(dir + "/duncan_chang.csv");
  std::string header;
  std::getline(dc, header);
  CHECK(header == "layers,a,b,R_f,K,n");
  int rows = 0;
  for (std::string line; std::getline(dc, line);) ++rows;
  CHECK(rows == 4);
  std::ifstream mc(dir + "/mohr_coulomb.csv");
  std::getline(mc, header);
  CHECK(header == "layers,c_kPa,phi_deg");
  std::ifstream rr(dir + "/reinforcement_R.csv");
  std::getline(rr, header);
  CHECK(header == "layers,sigma3_kPa,R");
  for (const char* fig : {"curves_sigma3_100kPa", "curves_3_layers", "duncan_chang_linear_fit",
                          "duncan_chang_modulus_fit", "mohr_circles", "strength_vs_layers",
                          "duncan_chang_model_check"}) {
    for (const char* ext : {".png", ".svg"}) {
      const auto p = std::filesystem::path(dir) / (std::string(fig) + ext);
      INFO(p.string());
      REQUIRE(std::filesystem::exists(p));
      CHECK(std::filesystem::file_size(p) > 2000);
    }
  }
  CHECK_THROWS_WITH(LoadLabData("/nonexistent/lab.csv"), Catch::Matchers::Contains("cannot open"));
}
