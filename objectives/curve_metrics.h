// Scalar metrics of a stress-strain curve that a geotechnical engineer reads
// off a triaxial test: peak deviator, strain at peak, secant modulus E50.
#pragma once
#include <vector>

namespace demcal {

struct CurveMetrics {
  double peak = 0;            // max deviator stress [Pa]
  double strain_at_peak = 0;  // [-]
  double e50 = 0;             // secant modulus at half the peak [Pa]
};

// strain must be non-decreasing and the same length as deviator.
CurveMetrics ComputeCurveMetrics(const std::vector<double>& strain,
                                 const std::vector<double>& deviator);

}  // namespace demcal
