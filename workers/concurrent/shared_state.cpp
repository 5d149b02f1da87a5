#include "workers/concurrent/shared_state.hpp"

#include <atomic>
#include <chrono>
#include <thread>

#include "workers/concurrent/worker_process.hpp"

namespace quadcrl::workers {

void write_state(shm::ParameterStore& store, const policy::Checkpoint& state) {
  store.write_theta(state.theta);
  store.write_phi(state.phi);
  store_statistics(store, state.normalizer);
  store.env_steps().store(state.counters.env_steps);
  store.updates().store(state.counters.updates);
}

std::optional<policy::Checkpoint> snapshot_state(shm::ParameterStore& store, const policy::Checkpoint& base, double wall_s) {
  policy::Checkpoint c = base;
  const std::atomic<std::uint64_t>& sequence = store.sync_control().publish_sequence;
  for (int attempt = 0;; ++attempt) {
    const std::uint64_t before = sequence.load(std::memory_order_acquire);
    store.read_theta(c.theta);
    store.read_phi(c.phi);
    load_statistics(store, c.normalizer);
    // θ and φ are read with acquire loads and the statistics under their mutex: if this copy
    // saw any value of a later publish, this second look sees that publish's odd value.
    if (before % 2 == 0 && sequence.load(std::memory_order_relaxed) == before) break;
    if (attempt == 100) return std::nullopt;
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  c.counters.env_steps = store.env_steps().load();
  c.counters.updates = store.updates().load();
  c.counters.wall_s = wall_s;
  return c;
}

}  // namespace quadcrl::workers
