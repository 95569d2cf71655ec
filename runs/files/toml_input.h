// Shared reading of TOML input files: parse errors with FILE:LINE, and
// quantities given as SI numbers or strings with units.
#pragma once
#include <toml++/toml.h>

#include <sstream>
#include <stdexcept>
#include <string>

#include "runs/files/units.h"

namespace demcal {

inline toml::table ParseTomlOrThrow(const std::string& text, const std::string& source) {
  try {
    return toml::parse(text, source);
  } catch (const toml::parse_error& e) {
    std::ostringstream s;
    s << source << ":" << e.source().begin.line << ": " << e.description();
    throw std::invalid_argument(s.str());
  }
}

// A number (taken in si_unit) or a string such as "4.4 MPa". `what` names the
// value in errors ("FILE: [clay] effective_modulus").
inline double TomlQuantity(const toml::node& node, const std::string& si_unit,
                           const std::string& what) {
  if (auto d = node.value<double>()) return *d;
  if (auto s = node.value<std::string>()) {
    try {
      return ParseQuantity(*s, si_unit);
    } catch (const std::invalid_argument& e) {
      throw std::invalid_argument(what + ": " + e.what());
    }
  }
  throw std::invalid_argument(what + " must be a number in " + si_unit +
                              " or a string with a unit");
}

}  // namespace demcal
