// The asynchronous rollout worker (thesis Algorithm 4, ATRPO), run in a forked child:
// attach to the job's segment, then repeat — copy θ'←θ, φ'←φ and the normaliser, roll out
// its own smaller batch (its 1/N share of the job's batch and environments), GAE, a TRPO step and an L-BFGS value fit on the
// local copies, and add the change into shared memory without locks (HOGWILD; scaled by the job's AsyncUpdateRule, see
// workers/concurrent/async_update.hpp); bump T, and the update count and the version if the change was applied; report in its
// worker slot and the metrics ring (a refused change's record too: its episodes were flown; the job's update count in it is
// unchanged). Environments are built here, after the fork.
#pragma once

#include <cstdint>
#include <string>

#include "shm/parameter_store.hpp"
#include "workers/concurrent/async_update.hpp"
#include "workers/concurrent/worker_process.hpp"
#include "workers/training/serial_trainer.hpp"

namespace quadcrl::workers {

// Runs until the store's stop flag is raised or T reaches `max_steps`. Returns the process
// exit code: 0 after a clean stop, 1 after an error (its text is in the worker slot).
int run_async_worker(const std::string& job_id, const shm::StoreLayout& layout, const TrainerConfig& job,
                     const AsyncUpdateRule& rule, int worker, JobShare share, std::int64_t max_steps);

}  // namespace quadcrl::workers
