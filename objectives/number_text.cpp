#include "number_text.h"

#include <cmath>
#include <cstdio>

namespace demcal {

std::string ExactNumber(double v) {
  if (std::isnan(v)) return "nan";
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%.17g", v);
  return buf;
}

}  // namespace demcal
