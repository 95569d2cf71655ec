// How far two threads can speed up work on this machine, whatever the
// kernel does: a compute-bound loop (a chain of square roots and divisions
// per element, in registers) and a loop that streams a working set of the
// given size (read-modify-write of 112-byte records, the size of a pair's
// history), each at 1 and 2 threads. Prints the rates and the 2/1 ratios.
//   g++ -O3 -fopenmp scaling_probe.cpp && ./a.out [MEGABYTES]
#include <omp.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <vector>

namespace {
struct Record {
  double v[14];  // 112 bytes
};

double Seconds(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

// Elements per second of a compute-bound loop on `threads` threads.
double ComputeRate(int threads, long n) {
  double sink = 0;
  const auto t0 = std::chrono::steady_clock::now();
#pragma omp parallel for reduction(+ : sink) num_threads(threads) schedule(static)
  for (long i = 0; i < n; ++i) {
    double x = 1.0 + 1e-9 * i;
    for (int k = 0; k < 8; ++k) x = std::sqrt(x + 1.0) / (1.0 + 1e-3 * x);
    sink += x;
  }
  const double s = Seconds(t0);
  if (sink == 42) std::puts("");
  return n / s;
}

// Records per second of a streaming read-modify-write over `records`.
double StreamRate(int threads, std::vector<Record>& r, int sweeps) {
  const long n = static_cast<long>(r.size());
  const auto t0 = std::chrono::steady_clock::now();
  for (int s = 0; s < sweeps; ++s) {
#pragma omp parallel for num_threads(threads) schedule(static)
    for (long i = 0; i < n; ++i)
      for (double& v : r[i].v) v = v * 0.999 + 1e-3;
  }
  return n * double(sweeps) / Seconds(t0);
}
}  // namespace

int main(int argc, char** argv) {
  const double mb = argc > 1 ? std::atof(argv[1]) : 20.0;
  std::vector<Record> r(static_cast<size_t>(mb * 1e6 / sizeof(Record)));
  for (auto& x : r)
    for (double& v : x.v) v = 1.0;
  const long n = 20000000;
  double c[3], m[3];
  for (int t = 1; t <= 2; ++t) {
    ComputeRate(t, n / 10);  // warm up
    c[t] = ComputeRate(t, n);
    StreamRate(t, r, 2);
    m[t] = StreamRate(t, r, 20);
  }
  std::printf("compute-bound: %.3g / %.3g elements/s at 1 / 2 threads, 2/1 = %.2f\n", c[1], c[2],
              c[2] / c[1]);
  std::printf("streaming %.0f MB of 112-byte records: %.3g / %.3g records/s, 2/1 = %.2f\n", mb,
              m[1], m[2], m[2] / m[1]);
  return 0;
}
