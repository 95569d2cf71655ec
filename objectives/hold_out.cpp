#include "hold_out.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "objectives/number_text.h"

namespace demcal {

bool HoldOutSelector::TakesTest(const TriaxialRecord& t) const {
  if (kind == kSigma3) return std::fabs(t.sigma3_kpa - value) <= 1e-9 * std::max(1.0, value);
  if (kind == kLayers) return t.layers == static_cast<int>(value);
  return false;
}

bool ParseHoldOut(const std::string& text, HoldOutSelector* out) {
  if (text == "volumetric") {
    out->kind = HoldOutSelector::kVolumetric;
    return true;
  }
  const size_t eq = text.find('=');
  if (eq == std::string::npos) return false;
  const std::string key = text.substr(0, eq), val = text.substr(eq + 1);
  size_t used = 0;
  double v = 0;
  try {
    v = std::stod(val, &used);
  } catch (const std::exception&) {
    return false;
  }
  if (used != val.size() || !std::isfinite(v)) return false;
  if (key == "sigma3" && v > 0) {
    out->kind = HoldOutSelector::kSigma3;
  } else if (key == "layers" && v >= 0 && v == std::floor(v)) {
    out->kind = HoldOutSelector::kLayers;
  } else {
    return false;
  }
  out->value = v;
  return true;
}

HoldOutSelector ParseHoldOutOrThrow(const std::string& text) {
  HoldOutSelector s;
  if (!ParseHoldOut(text, &s))
    throw std::invalid_argument(
        "unknown hold-out '" + text +
        "'; hold out sigma3=KPA (the tests at that confining pressure), layers=N (the tests "
        "with N geogrid layers) or volumetric (every test's volume change)");
  return s;
}

HeldOut ResolveHoldOut(const LabData& lab, const std::vector<std::string>& hold_out) {
  HeldOut h;
  h.tests.assign(lab.tests.size(), false);
  auto recorded = [&](bool layers) {
    std::vector<double> v;
    for (const auto& t : lab.tests) v.push_back(layers ? t.layers : t.sigma3_kpa);
    std::sort(v.begin(), v.end());
    v.erase(std::unique(v.begin(), v.end()), v.end());
    std::string out;
    for (double x : v) out += (out.empty() ? "" : ", ") + ExactNumber(x);
    return out;
  };
  for (const std::string& text : hold_out) {
    const HoldOutSelector sel = ParseHoldOutOrThrow(text);
    if (sel.kind == HoldOutSelector::kVolumetric) {
      if (std::none_of(lab.tests.begin(), lab.tests.end(),
                       [](const TriaxialRecord& t) { return !t.volumetric_strain.empty(); }))
        throw std::invalid_argument(
            "--hold-out volumetric, but no recorded test carries the volume change; hold out "
            "a sigma3 or a layer count instead");
      h.volumetric = true;
      continue;
    }
    bool any = false;
    for (size_t t = 0; t < lab.tests.size(); ++t)
      if (sel.TakesTest(lab.tests[t])) h.tests[t] = any = true;
    if (!any)
      throw std::invalid_argument("--hold-out " + text + " selects no recorded test (recorded " +
                                  (sel.kind == HoldOutSelector::kSigma3
                                       ? "sigma3: " + recorded(false) + " kPa"
                                       : "layer counts: " + recorded(true)) +
                                  ")");
  }
  if (!h.tests.empty() && std::all_of(h.tests.begin(), h.tests.end(), [](bool b) { return b; }))
    throw std::invalid_argument(
        "--hold-out holds out every recorded test; leave some for the free parameters to be "
        "fitted to");
  return h;
}

std::string HeldOutTestName(const TriaxialRecord& t) {
  return "sigma3 " + ExactNumber(t.sigma3_kpa) + " kPa, " + std::to_string(t.layers) + " layer(s)";
}

std::string DescribeHeldOut(const LabData& lab, const HeldOut& held) {
  std::string what;
  for (size_t t = 0; t < lab.tests.size() && t < held.tests.size(); ++t)
    if (held.tests[t]) what += (what.empty() ? "" : "; ") + HeldOutTestName(lab.tests[t]);
  if (held.volumetric) what += (what.empty() ? "" : "; ") + std::string("every volume change");
  return what;
}

LabData WithoutHeldOut(const LabData& lab, const HeldOut& held) {
  LabData out = lab;
  out.tests.clear();
  for (size_t t = 0; t < lab.tests.size(); ++t) {
    if (t < held.tests.size() && held.tests[t]) continue;
    out.tests.push_back(lab.tests[t]);
    if (held.volumetric) out.tests.back().volumetric_strain.clear();
  }
  return out;
}

}  // namespace demcal
