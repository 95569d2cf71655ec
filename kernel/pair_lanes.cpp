// StepPairLanes: the plain x86-64 build of the lanes, and the choice of the
// AVX2 build (pair_lanes_avx2.cpp) where the processor has it. Both give the
// same bits: each lane is the scalar law's arithmetic.
#include "pair_lanes.h"

#include <immintrin.h>

#include <atomic>

namespace demcal {

namespace lanes_sse2 {
// The lanes are inlined helpers of one function: no vector crosses an ABI
// (the warning is given at the end of the file, so it stays off to there).
#pragma GCC diagnostic ignored "-Wpsabi"
#include "pair_lanes_impl.h"
}  // namespace lanes_sse2

void StepPairLanesAvx2(const PairLanesJob& job, size_t k0, size_t k1);

namespace {
std::atomic<bool> force_baseline{false};
}  // namespace

bool PairLanesUseAvx2() {
  static const bool avx2 = __builtin_cpu_supports("avx2");
  return avx2 && !force_baseline.load(std::memory_order_relaxed);
}
void ForceBaselinePairLanes(bool on) { force_baseline = on; }

void StepPairLanes(const PairLanesJob& job, size_t k0, size_t k1) {
  if (PairLanesUseAvx2())
    StepPairLanesAvx2(job, k0, k1);
  else
    lanes_sse2::StepPairLanesImpl(job, k0, k1);
}

}  // namespace demcal
