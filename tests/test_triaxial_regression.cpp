// A small plain-clay triaxial test (scale 3, ~1,000 particles, seed 1, 100 kPa,
// the seed study's Table 5 clay parameters) must stay within the trajectory
// chaos of its reference curve: the kernel is bit-deterministic on one build,
// but any change of the floating-point path (another libm, a reordered sum)
// moves the curve as a 1e-12 change of a parameter does.
#include <catch2/catch.hpp>

#include "kernel/specimen.h"
#include "kernel/triaxial_protocol.h"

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

TEST_CASE("scale-3 plain-clay triaxial at 100 kPa stays within the chaos of its reference",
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
  // Reference [Pa], recorded with physics version 2 (the packing of version
  // 1, recorded at 4c182bc, gave 57.277, 90.248, 104.657 and 104.658 kPa:
  // another sample, as seeds differ, docs/performance.md). The chaos,
  // measured as the s.d. over six runs with the friction moved by k x 1e-12
  // (k = 0..5): 0.08% of q at 5% and 10% strain, 0.5% at 15% and of the
  // peak. The bands are about six and four of those.
  const double q5 = 59.109e3, q10 = 90.693e3, q15 = 92.586e3, peak = 100.071e3;
  const double r5 = At(r.curve, 0.05, &CurvePoint::deviator_stress);
  const double r10 = At(r.curve, 0.10, &CurvePoint::deviator_stress);
  const double r15 = At(r.curve, 0.15, &CurvePoint::deviator_stress);
  INFO("q at 5/10/15%: " << r5 << " " << r10 << " " << r15 << " Pa, peak " << r.peak_deviator);
  CHECK(r5 == Approx(q5).epsilon(0.005));
  CHECK(r10 == Approx(q10).epsilon(0.005));
  CHECK(r15 == Approx(q15).epsilon(0.02));
  CHECK(r.peak_deviator == Approx(peak).epsilon(0.02));
  // Contractive, as the consolidated clay should be; sigma3 held within 1%.
  CHECK(At(r.curve, 0.15, &CurvePoint::volumetric_strain) > 0.02);
  for (const CurvePoint& p : r.curve) CHECK(std::fabs(p.confining_stress / 100e3 - 1) < 0.01);
  CHECK(r.max_inertial_number < 1e-3);
  CHECK(r.bonds_installed > r.particles);  // about two bonds per particle
  CHECK(!r.breaks.empty());                // bonds fail during shear
}
