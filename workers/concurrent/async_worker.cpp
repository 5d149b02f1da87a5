#include "workers/concurrent/async_worker.hpp"

#include <algorithm>
#include <vector>

#include "workers/concurrent/worker_process.hpp"

namespace quadcrl::workers {

int run_async_worker(const std::string& job_id, const shm::StoreLayout& layout, const TrainerConfig& job,
                     const AsyncUpdateRule& rule, int worker, JobShare share, std::int64_t max_steps) {
  return run_worker_process(job_id, layout, worker, [&](shm::ParameterStore& store, shm::WorkerSlot& slot) {
    TrainerConfig config = worker_config(job, share.first + worker, share.total);
    config.trpo = worker_trpo_config(config.trpo, rule, share.total);
    SerialTrainer trainer(config);
    std::vector<float> theta_start(layout.theta_count), phi_start(layout.phi_count);
    std::vector<float> theta_delta(layout.theta_count), phi_delta(layout.phi_count);
    policy::ObservationMoments batch_moments;
    slot.state.store(shm::WorkerState::kRunning);
    while (!store.stop_requested() && store.env_steps().load() < max_steps) {
      const std::int64_t start_version = store.version().load();  // before θ: staleness errs high
      load_shared(store, trainer);
      std::copy(trainer.theta().begin(), trainer.theta().end(), theta_start.begin());
      std::copy(trainer.phi().begin(), trainer.phi().end(), phi_start.begin());
      const UpdateReport r = trainer.iterate();
      if (job.normalize_observations) batch_moments.compute(trainer.last_batch_observations());  // before the lock
      const LocalUpdate local{start_version, theta_start,   trainer.theta(),
                              phi_start,     trainer.phi(), job.normalize_observations ? &batch_moments : nullptr};
      const bool applied = apply_async_update(store, rule, share.total, local, {theta_delta, phi_delta});
      const std::int64_t steps = store.env_steps().fetch_add(r.batch_steps) + r.batch_steps;
      const std::int64_t updates = applied ? store.updates().fetch_add(1) + 1 : store.updates().load();
      report_update(store, slot, worker, r, steps, updates);
    }
  });
}

}  // namespace quadcrl::workers
