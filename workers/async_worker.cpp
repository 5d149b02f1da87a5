#include "workers/async_worker.hpp"

#include <span>
#include <vector>

#include "faults/crash_point.hpp"
#include "workers/worker_process.hpp"

namespace quadcrl::workers {

namespace {

// delta = scale · (now − start), element-wise.
void scaled_change(std::span<const float> now, std::span<const float> start, float scale, std::span<float> delta) {
  for (std::size_t i = 0; i < delta.size(); ++i) delta[i] = scale * (now[i] - start[i]);
}

}  // namespace

int run_async_worker(const std::string& job_id, const shm::StoreLayout& layout, const TrainerConfig& job, int worker,
                     std::int64_t max_steps) {
  return run_worker_process(job_id, layout, worker, [&](shm::ParameterStore& store, shm::WorkerSlot& slot) {
    SerialTrainer trainer(worker_config(job, worker, layout.worker_count));
    std::vector<float> theta_start(layout.theta_count), phi_start(layout.phi_count);
    std::vector<float> theta_delta(layout.theta_count), phi_delta(layout.phi_count);
    policy::ObservationMoments batch_moments;
    // Δ = (local − start) / N, added without locks. N workers step from nearly the same θ at
    // once; unscaled, their sum overshoots the trust region N-fold (measured: 4 unscaled
    // workers never learned the hover, scaled ones all did).
    const float scale = 1.0f / static_cast<float>(layout.worker_count);
    slot.state.store(shm::WorkerState::kRunning);
    while (!store.stop_requested() && store.env_steps().load() < max_steps) {
      load_shared(store, trainer);
      std::copy(trainer.theta().begin(), trainer.theta().end(), theta_start.begin());
      std::copy(trainer.phi().begin(), trainer.phi().end(), phi_start.begin());
      const UpdateReport r = trainer.iterate();
      scaled_change(trainer.theta(), theta_start, scale, theta_delta);
      scaled_change(trainer.phi(), phi_start, scale, phi_delta);
      store.add_theta(theta_delta);
      store.add_phi(phi_delta);
      faults::crash_point(faults::CrashPoint::kParameterAdd);
      if (job.normalize_observations) {
        batch_moments.compute(trainer.last_batch_observations());  // before the lock
        merge_statistics(store, batch_moments);
      }
      const std::int64_t steps = store.env_steps().fetch_add(r.batch_steps) + r.batch_steps;
      const std::int64_t updates = store.updates().fetch_add(1) + 1;
      store.version().fetch_add(1);
      report_update(store, slot, worker, r, steps, updates);
    }
  });
}

}  // namespace quadcrl::workers
