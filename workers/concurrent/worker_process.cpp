#include "workers/concurrent/worker_process.hpp"

#include <unistd.h>

#include <cstring>

#include "core/clock.hpp"

namespace quadcrl::workers {

TrainerConfig worker_config(const TrainerConfig& job, int worker, int workers) {
  TrainerConfig c = job;
  c.seed = job.seed + static_cast<std::uint64_t>(worker) * 1'000'003ULL;
  c.batch_steps = (job.batch_steps + workers - 1) / workers;
  c.envs = (job.envs + workers - 1) / workers;
  return c;
}

int run_worker_process(const std::string& job_id, const shm::StoreLayout& layout, int worker,
                       const std::function<void(shm::ParameterStore&, shm::WorkerSlot&)>& loop) {
  shm::ParameterStore store = shm::ParameterStore::attach(job_id, layout);
  shm::WorkerSlot& slot = store.slot(worker);
  slot.pid.store(::getpid());
  slot.heartbeat_ns.store(monotonic_ns());
  slot.state.store(shm::WorkerState::kStarting);
  try {
    loop(store, slot);
    slot.state.store(shm::WorkerState::kStopped);
    return 0;
  } catch (const std::exception& e) {
    std::strncpy(slot.last_error, e.what(), shm::kErrorTextSize - 1);
    slot.state.store(shm::WorkerState::kFailed);
    return 1;
  }
}

void load_statistics(shm::ParameterStore& store, policy::ObservationNormalizer& normalizer) {
  store.with_statistics([&](double& count, std::span<double> mean, std::span<double> m2) {
    normalizer.restore(count, Eigen::Map<const Eigen::VectorXd>(mean.data(), mean.size()),
                       Eigen::Map<const Eigen::VectorXd>(m2.data(), m2.size()));
  });
}

void store_statistics(shm::ParameterStore& store, const policy::ObservationNormalizer& normalizer) {
  store.with_statistics([&](double& count, std::span<double> mean, std::span<double> m2) {
    count = normalizer.count();
    Eigen::Map<Eigen::VectorXd>(mean.data(), mean.size()) = normalizer.mean();
    Eigen::Map<Eigen::VectorXd>(m2.data(), m2.size()) = normalizer.sum_of_squares();
  });
}

void merge_statistics(shm::ParameterStore& store, const policy::ObservationMoments& batch) {
  store.with_statistics(
      [&](double& count, std::span<double> mean, std::span<double> m2) { policy::merge_moments(count, mean, m2, batch); });
}

void load_shared(shm::ParameterStore& store, SerialTrainer& trainer) {
  store.read_theta(trainer.theta());
  store.read_phi(trainer.phi());
  load_statistics(store, trainer.normalizer());
  trainer.set_update_counter(store.updates().load());
}

void report_update(shm::ParameterStore& store, shm::WorkerSlot& slot, int worker, const UpdateReport& r, std::int64_t steps,
                   std::int64_t updates) {
  slot.env_steps.fetch_add(r.batch_steps);
  slot.episodes.store(r.counters.episodes);
  slot.updates.fetch_add(1);
  slot.last_return.store(r.mean_return);
  slot.heartbeat_ns.store(monotonic_ns());
  store.publish({worker, steps, updates, r.mean_return, r.mean_episode_s, r.trpo.kl, r.trpo.entropy, r.value_loss,
                 static_cast<double>(r.batch_steps), r.rollout_s + r.update_s});
}

}  // namespace quadcrl::workers
