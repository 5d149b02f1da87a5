// The job's learning state between a policy::Checkpoint and the shared-memory store: θ, φ,
// the normaliser's statistics and the counters (env steps, updates) go in once, before the
// workers start, and come out as consistent copies for checkpoints and evaluations.
//
// Called by the job runner only; the store is written concurrently by the workers, which is
// why a copy can fail (see snapshot_state). Not thread-safe (one ParameterStore per thread).
#pragma once

#include <optional>

#include "policy/checkpoint.hpp"
#include "shm/parameter_store.hpp"

namespace quadcrl::workers {

// Writes `state`'s parameters, statistics and counters into the store.
void write_state(shm::ParameterStore& store, const policy::Checkpoint& state);

// `base` (task, specs) with θ, φ, statistics and counters as they are in the store now and
// wall-clock `wall_s`. In sync mode the copy is retried until no publish overlapped it
// (async mode never publishes: HOGWILD adds land whenever they land); nullopt if the
// publisher died halfway: the sequence stays odd until the next round's publish moves it
// past the dead writer's value (shm::begin_publish), so only this copy is lost.
std::optional<policy::Checkpoint> snapshot_state(shm::ParameterStore& store, const policy::Checkpoint& base, double wall_s);

}  // namespace quadcrl::workers
