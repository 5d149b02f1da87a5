#include "workers/concurrent/sync_worker.hpp"

#include <algorithm>

#include "core/clock.hpp"
#include "faults/crash_point.hpp"
#include "shm/sync_group.hpp"
#include "workers/concurrent/sync_reducer.hpp"
#include "workers/concurrent/worker_process.hpp"

namespace quadcrl::workers {

namespace {

void publish_state(shm::ParameterStore& store, SerialTrainer& trainer) {
  const std::uint64_t begun = shm::begin_publish(store.sync_control());  // odd: being written
  store.write_theta(trainer.theta());
  faults::crash_point(faults::CrashPoint::kSyncPublish);
  store.write_phi(trainer.phi());
  store_statistics(store, trainer.normalizer());
  shm::end_publish(store.sync_control(), begun);
}

bool group_agrees_to_stop(shm::ParameterStore& store, shm::SyncGroup& group, std::int64_t max_steps) {
  double votes = store.stop_requested() || store.env_steps().load() >= max_steps ? 1.0 : 0.0;
  group.sum({&votes, 1});
  return votes > 0;
}

}  // namespace

std::int64_t sync_buffer_size(std::int64_t theta_count, std::int64_t phi_count, int observation_size) {
  // The largest reduction: a gradient plus its weight, a value gradient plus loss and weight,
  // or the normaliser's 2·d + 1 sums.
  return std::max({theta_count + 1, phi_count + 2, 2 * std::int64_t{observation_size} + 1}) + 8;
}

int run_sync_worker(const std::string& job_id, const shm::StoreLayout& layout, const TrainerConfig& job, int worker,
                    JobShare share, std::int64_t max_steps) {
  return run_worker_process(job_id, layout, worker, [&](shm::ParameterStore& store, shm::WorkerSlot& slot) {
    shm::SyncGroup group(store, worker);
    SyncReducer reducer(group);
    SerialTrainer trainer(worker_config(job, share.first + worker, share.total), std::nullopt, &reducer);
    load_shared(store, trainer);  // the job's start (or, respawned, the last published state)
    slot.state.store(shm::WorkerState::kRunning);
    for (;;) {
      try {
        group.rejoin();
        if (group.leader()) publish_state(store, trainer);
        group.barrier();
        load_shared(store, trainer);
        if (group_agrees_to_stop(store, group, max_steps)) return store.request_stop();
        const UpdateReport r = trainer.iterate();
        if (!group.leader()) {
          slot.heartbeat_ns.store(monotonic_ns());
          continue;
        }
        // The leader speaks for the group: one metrics record per update, like serial.
        const std::int64_t steps = store.env_steps().fetch_add(r.batch_steps) + r.batch_steps;
        const std::int64_t updates = store.updates().fetch_add(1) + 1;
        store.version().fetch_add(1);
        report_update(store, slot, worker, r, steps, updates);
      } catch (const shm::SyncAborted&) {
        // A worker died; rejoin and start the round over from the leader's state.
      }
    }
  });
}

}  // namespace quadcrl::workers
