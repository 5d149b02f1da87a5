// The synchronous rollout worker (sync mode), run in a forked child: N workers roll out
// their parts of one batch with the same θ and compute ONE TRPO update and ONE value fit
// data-parallel — every gradient, Fisher-vector product, line-search trial and L-BFGS
// evaluation is reduced over the group through shared memory (shm/sync_group.hpp), so all
// of them take the step a serial update on the concatenated batch would take.
//
// A round: rejoin the group; the leader publishes θ, φ and the normaliser into the store
// (under the store's publish seqlock, for checkpoints); everyone loads them; the group votes
// on stopping; roll out and update. When a worker dies, the runner aborts the round: the
// survivors and the respawned worker rejoin and start over from the leader's state.
#pragma once

#include <cstdint>
#include <string>

#include "shm/parameter_store.hpp"
#include "workers/concurrent/worker_process.hpp"
#include "workers/training/serial_trainer.hpp"

namespace quadcrl::workers {

// Runs until the group agrees to stop (the store's stop flag, or T ≥ `max_steps`; on several
// hosts the vote is summed over them too), then raises the store's stop flag so that its
// runner knows it was the end. Returns the process exit code: 0 after a clean stop, 1 after
// an error.
int run_sync_worker(const std::string& job_id, const shm::StoreLayout& layout, const TrainerConfig& job, int worker,
                    JobShare share, std::int64_t max_steps);

// Doubles per worker the sync buffers need for a job of these sizes.
std::int64_t sync_buffer_size(std::int64_t theta_count, std::int64_t phi_count, int observation_size);

}  // namespace quadcrl::workers
