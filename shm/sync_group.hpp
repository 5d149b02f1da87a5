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
// round restarts from the leader's θ, φ and statistics (see workers/concurrent/sync_worker.hpp).
//
// Proxy: a group may end in one member that is no worker but a thread of the job runner,
// which takes the host's sum on to other hosts (workers/mpi/mpi_proxy.hpp: forked workers
// must not call MPI themselves). Then a sum is: write your part, barrier; the proxy adds the
// parts in worker order and turns that into the sum over every host, in its own buffer;
// barrier; every worker copies the proxy's buffer, so all workers of all hosts hold the same
// bits. No third barrier: a worker's buffer is rewritten, and the proxy's, only after the
// next sum's first barrier, which every reader of the old ones has passed.
#pragma once

#include <atomic>
#include <cstdint>
#include <functional>
#include <span>
#include <stdexcept>

#include "shm/parameter_store.hpp"

namespace quadcrl::shm {

struct SyncAborted : std::runtime_error {
  SyncAborted() : std::runtime_error("sync round aborted: a worker of the group died") {}
};

// Thrown in a member waiting at a barrier once its `cancelled` flag is raised.
struct SyncCancelled : std::runtime_error {
  SyncCancelled() : std::runtime_error("sync group: waiting cancelled") {}
};

class SyncGroup {
 public:
  // Member `worker` of the store's group (layout().worker_count members, the proxy last).
  // A raised `cancelled` ends its waits (a proxy whose workers have exited).
  SyncGroup(ParameterStore& store, int worker, const std::atomic<bool>* cancelled = nullptr);

  // Enters the current epoch and waits for the whole group there.
  void rejoin();
  // Waits until all N workers arrived; throws SyncAborted if the epoch changes first.
  void barrier();
  // Replaces `values` by their element-wise sum over the group, summed in worker order so
  // every worker receives bit-identical sums; every worker calls it with the same size.
  void sum(std::span<double> values);

  bool leader() const;

  // The proxy's side of one barrier of the workers: returns after a plain barrier, or, when
  // the workers are summing, after handing `across` the host's sum in place (it makes the
  // sum over every host of it) and the barrier that releases the workers.
  void serve_as_proxy(const std::function<void(std::span<double>)>& across);

 private:
  bool proxied() const;
  std::uint32_t pass_barrier();  // barrier(); returns the generation it passed

  ParameterStore& store_;
  SyncControl& control_;
  WorkerSlot& slot_;
  const int worker_, size_;
  const std::atomic<bool>* cancelled_;
  std::uint32_t epoch_ = 0;
};

// Called by the job runner after a worker died and before its replacement starts: aborts
// the round in progress and names the worker the next round starts from.
void abort_sync_round(ParameterStore& store, int new_leader);

// Makes the store's last member the group's proxy; call before any member starts.
void add_sync_proxy(ParameterStore& store);

}  // namespace quadcrl::shm
