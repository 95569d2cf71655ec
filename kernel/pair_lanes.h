// The contact law over four pairs at once, for the time step's common case:
// no pair effect active, no energy ledger. Each lane performs the scalar
// law's operations in the same order (IEEE add, multiply, divide and root
// are the same in a vector lane; no fused multiply-add), so a pair computed
// here is bit-identical to StepPair: the lanes change the speed, not the
// physics. Runs on AVX2 where the processor has it, else in SSE2 halves.
#pragma once
#include <cstddef>
#include <cstdint>

#include "contact_state.h"
#include "physics_model.h"

namespace demcal {

struct PairLanesJob {
  const uint32_t *row_of, *col;
  const double *x, *y, *z, *vx, *vy, *vz, *wx, *wy, *wz, *radius;
  const uint8_t* group;
  const PairParams (*pair)[kNumGroups];
  double dt;
  ContactState* state;
  uint8_t* flags;
  // Per pair of [k0, k1), q = k - k0: the force on i, the torque on i
  // (arm x force + moment) and the torque on j, lane-major (component c of
  // pair q at out[36 (q / 4) + 4 c + q % 4]; room for k1 - k0 rounded up to
  // 4); and its status: bit 0 the pair interacts, bits 1-2 the BondFailure
  // of a bond that failed this step.
  double* out;
  uint8_t* status;
};

// Steps the pairs [k0, k1) (CSR order) with the law; writes their history,
// flags and the job's per-pair outputs.
void StepPairLanes(const PairLanesJob& job, size_t k0, size_t k1);

// Whether StepPairLanes runs the AVX2 build (the processor has it and no
// override); tests set the override to check the plain build's bits too.
bool PairLanesUseAvx2();
void ForceBaselinePairLanes(bool on);

}  // namespace demcal
