// The lanes compiled for AVX2 (this file alone is built with -mavx2, and
// without -mfma: no contraction, so the bits are the scalar law's). Only
// StepPairLanesAvx2 leaves this file; pair_lanes.cpp calls it when the
// processor has AVX2.
#include <immintrin.h>

#include "pair_lanes.h"

namespace demcal {

namespace lanes_avx2 {
// The lanes are inlined helpers of one function: no vector crosses an ABI
// (the warning is given at the end of the file, so it stays off to there).
#pragma GCC diagnostic ignored "-Wpsabi"
#include "pair_lanes_impl.h"
}  // namespace lanes_avx2

void StepPairLanesAvx2(const PairLanesJob& job, size_t k0, size_t k1) {
  lanes_avx2::StepPairLanesImpl(job, k0, k1);
}

}  // namespace demcal
