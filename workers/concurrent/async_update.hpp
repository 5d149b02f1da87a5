// How an asynchronous worker's finished update enters the shared θ and φ (job fields
// async_update and async_max_staleness; the measurements behind them are in docs/results.md,
// "Asynchronous variants"):
//   kScaled    θ += Δθ/N, φ += Δφ/N with the job's trust region δ per worker: the thesis's
//              Algorithm 4 as this project ran it so far (N steps taken from nearly the same
//              θ at once add up to about one);
//   kSplitKl   θ += Δθ, φ += Δφ unscaled, each worker's TRPO step bounded by δ/N instead: the
//              KL of independent steps adds up, so N of them stay near δ (collinear ones, whose
//              lengths add, up to N·δ);
//   kUnscaled  θ += Δθ, φ += Δφ unscaled with δ per worker: each worker a serial trainer whose
//              steps arrive about N − 1 versions late.
// Every change is added to the θ and φ in the store at the time (HOGWILD), never written over
// them. With max_staleness k > 0 a change computed from a θ more than k versions old (other
// workers applied more than k updates since this one loaded it) is refused whole: θ, φ and
// the normaliser statistics stay as they are and the version is not bumped; its env steps
// still count. The check and the add are not atomic (an update may land between them), as
// nothing in HOGWILD is.
#pragma once

#include <cstdint>
#include <span>
#include <string>

#include "policy/networks/observation_normalizer.hpp"
#include "policy/trpo/trpo.hpp"
#include "shm/parameter_store.hpp"
#include "workers/concurrent/async_update_rule.hpp"

namespace quadcrl::workers {

// The trust region of one of `workers` workers' TRPO steps.
policy::TrpoConfig worker_trpo_config(const policy::TrpoConfig& job, const AsyncUpdateRule& rule, int workers);

// A worker's finished update: the shared state it started from (θ, φ and the store's version
// when it loaded them), where its local copies ended, and its batch's observation moments
// (null for a job that does not normalise observations).
struct LocalUpdate {
  std::int64_t start_version = 0;
  std::span<const float> theta_start, theta_end, phi_start, phi_end;
  const policy::ObservationMoments* batch_moments;
};

// Scratch buffers for the changes (θ- and φ-sized), reused so that an update allocates nothing.
struct UpdateScratch {
  std::span<float> theta_delta, phi_delta;
};

// Applies `local` to the store by `rule` for a job of `workers` workers (θ, φ, statistics,
// then version + 1) and returns true, or refuses a stale one and returns false having
// changed nothing.
bool apply_async_update(shm::ParameterStore& store, const AsyncUpdateRule& rule, int workers, const LocalUpdate& local,
                        UpdateScratch scratch);

}  // namespace quadcrl::workers
