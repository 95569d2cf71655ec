// Numbers as text that reads back to the same double: journal cells, run
// keys and the exact values quoted in messages.
#pragma once
#include <string>

namespace demcal {

// "%.17g"; "nan" for NaN.
std::string ExactNumber(double v);

}  // namespace demcal
