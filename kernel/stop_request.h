// A cooperative stop for long work: a host that must not be killed (the
// Python module, on Ctrl-C) asks the running simulations to end, and each
// throws StopRequestedError at its next check (every 1024 time steps, in
// DemSystem::Step) instead of the process ending. Nothing half-done is kept:
// the executor journals finished runs only, and it lets this error through
// rather than recording the run as failed.
#pragma once
#include <stdexcept>

namespace demcal {

class StopRequestedError : public std::runtime_error {
 public:
  StopRequestedError();
};

void RequestStop();
void ClearStopRequest();
bool StopRequested();
// Throws StopRequestedError when a stop was requested.
void ThrowIfStopRequested();

}  // namespace demcal
