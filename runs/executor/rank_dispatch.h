// Batches of runs across MPI ranks, for every runner of the executor (the
// calibration's and the diagnosis' DemRunner, the campaign): under mpirun
// every rank runs the same program (SPMD), rank 0 decides which runs a
// batch needs (its journal), hands them out one at a time to the other
// ranks, journals each result as it arrives and broadcasts the batch's
// results, so every rank takes the same next decision. Off mpirun (or on
// one rank) nothing here is used and the local pool runs the batch.
#pragma once
#include <cstddef>
#include <functional>
#include <string>
#include <vector>

namespace demcal {

// True when started by mpirun with more than one rank (MPI initialised on
// the first call, finalised at exit).
bool DistributedRanks();
int RankIndex();  // 0 without MPI
int RankCount();  // 1 without MPI

// One batch. Rank 0: hands `ids` to ranks 1.. one at a time and calls
// arrived(id, text) for each result as it arrives (in arrival order);
// the other ranks: run(id) for every id they are sent, its result as text,
// until the batch ends (their `ids` and `arrived` are not used). Every rank
// must call it for every batch, in the same order.
void DispatchToRanks(const std::vector<size_t>& ids, const std::function<std::string(size_t)>& run,
                     const std::function<void(size_t, const std::string&)>& arrived);

// Rank 0's text on every rank.
void BroadcastText(std::string* text);

// For the commands that journal their runs: a SIGTERM or SIGINT makes rank
// 0 say that the finished runs are kept and how to go on (--resume).
// Nothing once LeaveSignalsToHost() was called.
void SayHowToResumeWhenStopped();
// For a host process that handles Ctrl-C itself (the Python module, which
// asks the runs to stop instead: kernel/stop_request.h).
void LeaveSignalsToHost();

// Ends every rank with `code` after an error on one of them (the others may
// be waiting for it); nothing without MPI.
void AbortRanks(int code);

}  // namespace demcal
