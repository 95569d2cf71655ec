// Recordings held out of a fit (cross-validation): "sigma3=KPA" (the tests
// at that confining pressure), "layers=N" (the tests with N geogrid layers)
// or "volumetric" (every test's volume change). The calibration fits the
// rest (`demcal calibrate --hold-out`), the diagnosis locates and tests on
// what that fit predicts for them (`demcal diagnose --hold-out`).
#pragma once
#include <string>
#include <vector>

#include "objectives/lab_data.h"

namespace demcal {

struct HoldOutSelector {
  enum Kind { kSigma3, kLayers, kVolumetric } kind = kVolumetric;
  double value = 0;  // kPa or layers
  // Whether the selector takes test t whole (kVolumetric: never).
  bool TakesTest(const TriaxialRecord& t) const;
};
// False for anything but the three forms (a positive sigma3, a whole
// non-negative layer count).
bool ParseHoldOut(const std::string& text, HoldOutSelector* out);
// The same, with the message for a wrong one.
HoldOutSelector ParseHoldOutOrThrow(const std::string& text);

struct HeldOut {
  std::vector<bool> tests;  // per test of the lab data: held out whole
  bool volumetric = false;  // every test's volume change held out
};
// Throws std::invalid_argument naming the entry that is malformed or selects
// nothing (with what is recorded), or when every test would be held out.
HeldOut ResolveHoldOut(const LabData& lab, const std::vector<std::string>& hold_out);
// "sigma3 200 kPa, 0 layer(s)": a test as the hold-out's words name it.
std::string HeldOutTestName(const TriaxialRecord& t);
// What `held` holds out, "sigma3 200 kPa, 0 layer(s); every volume change".
std::string DescribeHeldOut(const LabData& lab, const HeldOut& held);
// The recordings without what `held` holds out (their warnings kept).
LabData WithoutHeldOut(const LabData& lab, const HeldOut& held);

}  // namespace demcal
