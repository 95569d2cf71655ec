#include "stop_request.h"

#include <atomic>

namespace demcal {

namespace {
std::atomic<bool> g_stop{false};
}  // namespace

StopRequestedError::StopRequestedError()
    : std::runtime_error("stopped on request (every run finished before is kept)") {}

void RequestStop() { g_stop.store(true, std::memory_order_relaxed); }
void ClearStopRequest() { g_stop.store(false, std::memory_order_relaxed); }
bool StopRequested() { return g_stop.load(std::memory_order_relaxed); }
void ThrowIfStopRequested() {
  if (StopRequested()) throw StopRequestedError();
}

}  // namespace demcal
