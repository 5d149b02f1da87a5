// Sync mode's meeting point: a barrier and an allreduce among the N workers of a job, on the
// parameter store's SyncControl and sync buffers. Each worker owns one SyncGroup.
//
// Barrier: one 64-bit word, epoch | generation | arrived, changed by compare-and-swap; the
// last worker to arrive bumps the generation and wakes the others (a process-shared futex,
// with a timeout so waiters keep their heartbeat). Allreduce: write your part into your
// buffer, barrier, sum every buffer in worker order (so all workers get bit-identical sums),
// barrier.
//
// Recovery: when a worker dies the job runner calls abort_sync_round(), which bumps the
// epoch. Every barrier of the old epoch that has not completed then throws SyncAborted in
// its waiters; they rejoin() at the new epoch together with the respawned worker, and the
// round restarts from the leader's θ, φ and statistics (see workers/sync_worker.hpp).
#pragma once

#include <cstdint>
#include <span>
#include <stdexcept>

#include "shm/parameter_store.hpp"

namespace quadcrl::shm {

struct SyncAborted : std::runtime_error {
  SyncAborted() : std::runtime_error("sync round aborted: a worker of the group died") {}
};

class SyncGroup {
 public:
  SyncGroup(ParameterStore& store, int worker);

  // Enters the current epoch and waits for the whole group there.
  void rejoin();
  // Waits until all N workers arrived; throws SyncAborted if the epoch changes first.
  void barrier();
  // Replaces `values` by their element-wise sum over the group, summed in worker order so
  // every worker receives bit-identical sums; every worker calls it with the same size.
  void sum(std::span<double> values);

  bool leader() const;

 private:
  ParameterStore& store_;
  SyncControl& control_;
  WorkerSlot& slot_;
  const int worker_, size_;
  std::uint32_t epoch_ = 0;
};

// Called by the job runner after a worker died and before its replacement starts: aborts
// the round in progress and names the worker the next round starts from.
void abort_sync_round(ParameterStore& store, int new_leader);

}  // namespace quadcrl::shm
