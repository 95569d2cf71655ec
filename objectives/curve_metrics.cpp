#include "curve_metrics.h"

#include <stdexcept>

namespace demcal {

CurveMetrics ComputeCurveMetrics(const std::vector<double>& strain,
                                 const std::vector<double>& deviator) {
  if (strain.size() != deviator.size() || strain.size() < 2)
    throw std::invalid_argument(
        "a curve needs at least two (strain, stress) points of equal count");
  CurveMetrics m;
  size_t ipeak = 0;
  for (size_t i = 0; i < deviator.size(); ++i)
    if (deviator[i] > deviator[ipeak]) ipeak = i;
  m.peak = deviator[ipeak];
  m.strain_at_peak = strain[ipeak];
  // First crossing of q_peak/2, linearly interpolated, from the curve's start.
  const double half = 0.5 * m.peak;
  const double q0 = deviator[0], e0 = strain[0];
  for (size_t i = 1; i <= ipeak; ++i) {
    if (deviator[i] >= half) {
      const double dq = deviator[i] - deviator[i - 1];
      const double t = dq > 0 ? (half - deviator[i - 1]) / dq : 0.0;
      const double e = strain[i - 1] + t * (strain[i] - strain[i - 1]);
      if (e > e0) m.e50 = (half - q0) / (e - e0);
      break;
    }
  }
  return m;
}

}  // namespace demcal
