#include "run_pool.h"

#include <algorithm>
#include <atomic>
#include <exception>
#include <mutex>
#include <thread>
#include <vector>

namespace demcal {

int PoolWorkers(int requested, int threads_per_run, size_t tasks) {
  const int cores = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  int w = requested > 0 ? requested : std::max(1, cores / std::max(1, threads_per_run));
  return std::max(1, std::min<int>(w, static_cast<int>(std::max<size_t>(1, tasks))));
}

void RunPool(size_t tasks, int workers, const std::function<void(size_t)>& run,
             const std::function<void(size_t)>& done) {
  std::atomic<size_t> next{0};
  std::atomic<bool> stop{false};
  std::mutex mu;
  std::exception_ptr error;
  auto worker = [&]() {
    while (!stop.load()) {
      const size_t k = next.fetch_add(1);
      if (k >= tasks) return;
      try {
        run(k);
        std::lock_guard<std::mutex> lock(mu);
        done(k);
      } catch (...) {
        std::lock_guard<std::mutex> lock(mu);
        if (!error) error = std::current_exception();
        stop.store(true);
      }
    }
  };
  if (workers <= 1 || tasks <= 1) {
    worker();
  } else {
    std::vector<std::thread> pool;
    for (int w = 0; w < workers; ++w) pool.emplace_back(worker);
    for (auto& t : pool) t.join();
  }
  if (error) std::rethrow_exception(error);
}

}  // namespace demcal
