#include "rank_dispatch.h"

#include <unistd.h>

#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <stdexcept>

#ifdef DEMCAL_WITH_MPI
// The C API only: the deprecated C++ bindings need a library we do not link.
#define OMPI_SKIP_MPICXX 1
#define MPICH_SKIP_MPICXX 1
#include <mpi.h>
#endif

namespace demcal {

namespace {
bool g_signals_to_host = false;

// A stop by a signal (a killed session, Ctrl-C; mpirun ends every rank
// with SIGTERM when one dies): rank 0 says what is kept and how to go on
// (write(2) only: a signal handler).
void OnTerminate(int sig) {
  const char* m =
      "demcal: stopped by a signal (a kill, Ctrl-C, or under mpirun a rank that died); every "
      "run finished before is in the journal: start the same command with --resume to go on\n";
  ssize_t ignored = write(2, m, std::strlen(m));
  (void)ignored;
  _exit(128 + sig);
}
}  // namespace

#ifdef DEMCAL_WITH_MPI
namespace {
constexpr int kTagWork = 11, kTagResult = 12;

bool StartedByMpirun() {
  // Only when started by mpirun: a plain run must not initialise MPI.
  return std::getenv("OMPI_COMM_WORLD_SIZE") != nullptr || std::getenv("PMI_SIZE") != nullptr;
}

// Fault injection for the tests: DEMCAL_FAULT_KILL_RANK=R and
// DEMCAL_FAULT_AFTER_RUNS=N make rank R kill itself (SIGKILL) when it is
// handed a run after finishing N.
bool KillMyselfNow(int rank, int finished) {
  const char* r = std::getenv("DEMCAL_FAULT_KILL_RANK");
  const char* n = std::getenv("DEMCAL_FAULT_AFTER_RUNS");
  return r && n && std::atoi(r) == rank && finished >= std::atoi(n);
}

void Finalize() {
  int finalized = 0;
  MPI_Finalized(&finalized);
  if (!finalized) MPI_Finalize();
}

int Size() {
  static const int size = [] {
    if (!StartedByMpirun()) return 1;
    int initialized = 0;
    MPI_Initialized(&initialized);
    if (!initialized) {
      MPI_Init(nullptr, nullptr);
      std::atexit(Finalize);
    }
    int s = 1, r = 0;
    MPI_Comm_size(MPI_COMM_WORLD, &s);
    MPI_Comm_rank(MPI_COMM_WORLD, &r);
    if (s > 1 && r == 0) std::signal(SIGTERM, OnTerminate);
    return s;
  }();
  return size;
}
}  // namespace

bool DistributedRanks() { return Size() > 1; }

int RankIndex() {
  if (Size() == 1) return 0;
  int r = 0;
  MPI_Comm_rank(MPI_COMM_WORLD, &r);
  return r;
}

int RankCount() { return Size(); }

void DispatchToRanks(const std::vector<size_t>& ids, const std::function<std::string(size_t)>& run,
                     const std::function<void(size_t, const std::string&)>& arrived) {
  const int size = Size();
  if (RankIndex() == 0) {
    size_t next = 0;
    int active = 0;
    for (int w = 1; w < size; ++w) {
      long long idx = -1;
      if (next < ids.size()) {
        idx = static_cast<long long>(ids[next++]);
        ++active;
      }
      MPI_Send(&idx, 1, MPI_LONG_LONG, w, kTagWork, MPI_COMM_WORLD);
    }
    while (active > 0) {
      MPI_Status st;
      MPI_Probe(MPI_ANY_SOURCE, kTagResult, MPI_COMM_WORLD, &st);
      int len = 0;
      MPI_Get_count(&st, MPI_CHAR, &len);
      std::string buf(static_cast<size_t>(len), '\0');
      MPI_Recv(buf.data(), len, MPI_CHAR, st.MPI_SOURCE, kTagResult, MPI_COMM_WORLD,
               MPI_STATUS_IGNORE);
      // The first line is the id, the rest the result.
      const size_t nl = buf.find('\n');
      const size_t id = std::stoul(buf.substr(0, nl));
      long long idx = -1;
      if (next < ids.size())
        idx = static_cast<long long>(ids[next++]);
      else
        --active;
      MPI_Send(&idx, 1, MPI_LONG_LONG, st.MPI_SOURCE, kTagWork, MPI_COMM_WORLD);
      if (arrived) arrived(id, buf.substr(nl + 1));
    }
  } else {
    static int finished = 0;  // over the process, for the fault injection
    while (true) {
      long long idx = -1;
      MPI_Recv(&idx, 1, MPI_LONG_LONG, 0, kTagWork, MPI_COMM_WORLD, MPI_STATUS_IGNORE);
      if (idx < 0) break;
      if (KillMyselfNow(RankIndex(), finished)) std::raise(SIGKILL);
      ++finished;
      const std::string msg = std::to_string(idx) + "\n" + run(static_cast<size_t>(idx));
      MPI_Send(msg.data(), static_cast<int>(msg.size()), MPI_CHAR, 0, kTagResult, MPI_COMM_WORLD);
    }
  }
}

void BroadcastText(std::string* text) {
  if (Size() == 1) return;
  long long n = static_cast<long long>(text->size());
  MPI_Bcast(&n, 1, MPI_LONG_LONG, 0, MPI_COMM_WORLD);
  text->resize(static_cast<size_t>(n));
  MPI_Bcast(text->data(), static_cast<int>(n), MPI_CHAR, 0, MPI_COMM_WORLD);
}

void AbortRanks(int code) {
  if (Size() == 1) return;
  std::fflush(stderr);
  std::fflush(stdout);
  MPI_Abort(MPI_COMM_WORLD, code);
}

#else

void AbortRanks(int) {}
bool DistributedRanks() { return false; }
int RankIndex() { return 0; }
int RankCount() { return 1; }
void DispatchToRanks(const std::vector<size_t>&, const std::function<std::string(size_t)>&,
                     const std::function<void(size_t, const std::string&)>&) {
  throw std::logic_error("DispatchToRanks without MPI");
}
void BroadcastText(std::string*) {}

#endif

void LeaveSignalsToHost() { g_signals_to_host = true; }

void SayHowToResumeWhenStopped() {
  if (g_signals_to_host || RankIndex() != 0) return;
  std::signal(SIGTERM, OnTerminate);
  std::signal(SIGINT, OnTerminate);
}

}  // namespace demcal
