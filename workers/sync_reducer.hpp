// The sync group's allreduce (shm/sync_group.hpp) as the Reducer the update's math takes
// (policy/trpo/reducer.hpp). shm knows nothing of learning and policy nothing of processes;
// this adapter is where the two meet. A sum larger than the group's buffers runs as several
// sums of one buffer each (a batch exchanged whole, workers/rollout_exchange.hpp). Not
// thread-safe, like the group it wraps.
#pragma once

#include <algorithm>
#include <span>

#include "policy/trpo/reducer.hpp"
#include "shm/sync_group.hpp"

namespace quadcrl::workers {

class SyncReducer final : public policy::Reducer {
 public:
  explicit SyncReducer(shm::SyncGroup& group) : group_(group) {}
  void sum(std::span<double> values) override {
    for (std::size_t done = 0; done < values.size(); done += group_.capacity())
      group_.sum(values.subspan(done, std::min(group_.capacity(), values.size() - done)));
  }

 private:
  shm::SyncGroup& group_;
};

}  // namespace quadcrl::workers
