// The one executor of DEM runs on this machine: a pool of workers pulling
// tasks dynamically, each finished task handed to `done` under one lock (so
// journaling is serial). Campaigns and calibrations both run through it;
// which worker ran a task never changes its result, because every run is
// deterministic for its inputs and results are stored by task, not by order.
#pragma once
#include <cstddef>
#include <functional>

namespace demcal {

// Workers for runs of `threads_per_run` OpenMP threads: requested > 0 wins,
// otherwise cores / threads_per_run (at least 1); never more than `tasks`.
int PoolWorkers(int requested, int threads_per_run, size_t tasks);

// Runs run(0..tasks-1) on `workers` threads; done(k) is called under a lock
// as each finishes. An exception from run or done stops handing out tasks
// and is rethrown here once the running ones finish.
void RunPool(size_t tasks, int workers, const std::function<void(size_t)>& run,
             const std::function<void(size_t)>& done);

}  // namespace demcal
