// The whole batch for every worker of a sync group that splits an update's tasks instead of
// its batch (SerialTrainer's UpdateTask): each worker rolls out its part, and gather_rollouts
// gives all of them the group's rollouts merged, through the group's sums.
//
// The merge is what one collector stepping every worker's environments would have packed:
// the parts' sequences side by side in worker order (part 0's environments first), as long
// as the longest, shorter ones tail-padded as RolloutCollector pads them; raw observations,
// episodes and env steps concatenated in the same order.
#pragma once

#include <span>
#include <vector>

#include "policy/trpo/reducer.hpp"
#include "workers/rollout.hpp"

namespace quadcrl::workers {

// Worker `worker` of `workers` contributes `mine`; every worker receives the same `whole`.
void gather_rollouts(policy::Reducer& reducer, int worker, int workers, const Rollout& mine, Rollout& whole);

// The merge alone: `parts` in order, into `whole`.
void merge_rollouts(std::span<const Rollout> parts, Rollout& whole);

}  // namespace quadcrl::workers
