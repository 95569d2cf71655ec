// A small plain-clay triaxial test (scale 3, ~1,000 particles, seed 1, 100 kPa,
// the seed study's Table 5 clay parameters) must stay within a stated band of
// the curve recorded when the kernel was first verified.
#include <catch2/catch.hpp>

#include "kernel/specimen.h"
#include "kernel/triaxial_test.h"

using namespace demcal;

namespace {
double At(const std::vector<CurvePoint>& c, double strain, double CurvePoint::*field) {
  for (size_t k = 1; k < c.size(); ++k)
    if (c[k].axial_strain >= strain) {
      const double t =
          (strain - c[k - 1].axial_strain) / (c[k].axial_strain - c[k - 1].axial_strain);
      return c[k - 1].*field + t * (c[k].*field - c[k - 1].*field);
    }
  return c.back().*field;
}
}  // namespace

TEST_CASE("scale-3 plain-clay triaxial at 100 kPa stays within +-10% of its reference",
          "[regression][triaxial]") {
  PackingOptions po;
  po.geometry.scale = 3;
  po.seed = 1;
  po.threads = 2;
  const Packing pk = GeneratePacking(po);
  TriaxialOptions o;
  o.snapshot_strains = {};
  o.system.threads = 2;
  const TriaxialResult r = RunTriaxial(pk, SingleMaterialModel(MicroParameters{}), o);
  // Reference (kPa), recorded 2026-12-13 with this configuration.
  const double q5 = 59.7e3, q10 = 96.7e3, q15 = 99.6e3, peak = 106.9e3;
  CHECK(At(r.curve, 0.05, &CurvePoint::deviator_stress) == Approx(q5).epsilon(0.10));
  CHECK(At(r.curve, 0.10, &CurvePoint::deviator_stress) == Approx(q10).epsilon(0.10));
  CHECK(At(r.curve, 0.15, &CurvePoint::deviator_stress) == Approx(q15).epsilon(0.10));
  CHECK(r.peak_deviator == Approx(peak).epsilon(0.10));
  // Contractive, as the consolidated clay should be; sigma3 held within 1%.
  CHECK(At(r.curve, 0.15, &CurvePoint::volumetric_strain) > 0.02);
  for (const CurvePoint& p : r.curve) CHECK(std::fabs(p.confining_stress / 100e3 - 1) < 0.01);
  CHECK(r.max_inertial_number < 1e-3);
  CHECK(r.bonds_installed > r.particles);  // about two bonds per particle
  CHECK(!r.breaks.empty());                // bonds fail during shear
}
