// The sync group's allreduce (shm/sync_group.hpp) as the Reducer the update's math takes
// (policy/trpo/reducer.hpp). shm knows nothing of learning and policy nothing of processes;
// this adapter is where the two meet. Not thread-safe, like the group it wraps.
#pragma once

#include <span>

#include "policy/trpo/reducer.hpp"
#include "shm/sync_group.hpp"

namespace quadcrl::workers {

class SyncReducer final : public policy::Reducer {
 public:
  explicit SyncReducer(shm::SyncGroup& group) : group_(group) {}
  void sum(std::span<double> values) override { group_.sum(values); }

 private:
  shm::SyncGroup& group_;
};

}  // namespace quadcrl::workers
