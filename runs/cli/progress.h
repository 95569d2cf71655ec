// Progress lines on stderr for long runs, at most one every two seconds.
#pragma once
#include <chrono>
#include <cstdio>
#include <memory>

#include "kernel/specimen.h"

namespace demcal {

inline ProgressFn StderrProgress(bool quiet) {
  if (quiet) return {};
  auto start = std::chrono::steady_clock::now();
  auto last = std::make_shared<std::chrono::steady_clock::time_point>(start);
  return [start, last](const StageProgress& p) {
    const auto now = std::chrono::steady_clock::now();
    if (now - *last < std::chrono::seconds(2)) return;
    *last = now;
    const double el = std::chrono::duration<double>(now - start).count();
    std::fprintf(stderr, "[%7.1f s] %-11s %5.1f%%  %s\n", el, p.stage.c_str(), 100 * p.fraction,
                 p.detail.c_str());
  };
}

}  // namespace demcal
