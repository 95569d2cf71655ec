// Quantities in input files: a bare number is taken in the parameter's SI
// unit; a string "4.4 MPa" is converted, and a unit of the wrong kind
// ("4.4 m" for a modulus) is an error naming both.
#pragma once
#include <string>

namespace demcal {

// Converts `text` ("33 kPa", "2650 kg/m^3", "0.3") to the SI unit `si_unit`
// ("Pa", "kg/m^3", "deg", "-", "m", "1/s"). Throws std::invalid_argument.
double ParseQuantity(const std::string& text, const std::string& si_unit);

}  // namespace demcal
