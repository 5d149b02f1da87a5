// What every forked rollout worker does around its own loop (async_worker, sync_worker):
// attach to the job's segment, announce itself in its slot, load the shared parameters,
// report each update, and turn an exception into state kFailed with its text.
#pragma once

#include <cstdint>
#include <functional>
#include <string>

#include "shm/parameter_store.hpp"
#include "workers/training/serial_trainer.hpp"

namespace quadcrl::workers {

// Worker `worker` of `workers`: its 1/N share of the job's batch and environments (rounded
// up; whole episodes each), and its own seed, job seed + worker · 1,000,003 (environments
// and exploration; each batch's streams also follow the job's update counter, see
// load_shared).
TrainerConfig worker_config(const TrainerConfig& job, int worker, int workers);

// Where a host's workers stand in the job: its worker k is the job's worker first + k of
// `total` (on several hosts, rank r's worker k is r·N + k of H·N: workers/mpi/mpi_world.hpp).
struct JobShare {
  int first = 0;
  int total = 1;
};

// Attaches, marks the slot starting, runs `loop(store, slot)` (which sets kRunning once it
// is ready) and marks it stopped. Returns the process exit code: 0 after a clean stop, 1
// after an error (its text is in the worker slot).
int run_worker_process(const std::string& job_id, const shm::StoreLayout& layout, int worker,
                       const std::function<void(shm::ParameterStore&, shm::WorkerSlot&)>& loop);

// The store's shared normaliser statistics, in and out, and a batch merged into them (an
// asynchronous worker's). None allocates: the cross-process mutex is held only to copy or merge.
void load_statistics(shm::ParameterStore& store, policy::ObservationNormalizer& normalizer);
void store_statistics(shm::ParameterStore& store, const policy::ObservationNormalizer& normalizer);
void merge_statistics(shm::ParameterStore& store, const policy::ObservationMoments& batch);

// θ, φ, the normaliser statistics and the job's update counter of the store into the trainer.
void load_shared(shm::ParameterStore& store, SerialTrainer& trainer);

// Updates the worker's slot and publishes the update's metrics record. `steps` and
// `updates` are the job's totals after this update.
void report_update(shm::ParameterStore& store, shm::WorkerSlot& slot, int worker, const UpdateReport& r, std::int64_t steps,
                   std::int64_t updates);

}  // namespace quadcrl::workers
