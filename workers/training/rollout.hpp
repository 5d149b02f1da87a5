// Collects a batch of complete episodes from several environments stepped in lockstep, so
// the policy runs as one matrix–matrix product per step for all of them.
//
// Every batch starts fresh episodes and ends each one (terminated or truncated), so no
// recurrent or environment state crosses batches, and every random stream of a batch — the
// exploration noise and each episode's reset seed, which fixes the whole episode (Env::reset)
// — is derived from (seed, batch index, stream). A batch thus depends only on its inputs and
// its index: resuming at the index the training counters hold replays nothing and skips
// nothing, bit for bit, with no generator or physics state saved.
//
// Each environment's steps become one packed sequence; a truncated episode is followed by
// one padding sample holding its final observation, whose value is the bootstrap V(s_T)
// (weight 0: it trains nothing).
//
// One caller at a time. With several threads, the environments' steps of a time step run
// on them (slices of the environments, each always on the same thread); the batch is the
// same bit for bit whatever the thread count. Buffers are reserved for an environment's
// expected share of the batch and keep their capacity, so the step loop does not allocate
// unless one environment takes far more than its share, and a batch of the same shape as
// the last (the same longest sequence and number of steps) allocates nothing at all.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <random>
#include <vector>

#include "policy/networks/gaussian_policy.hpp"
#include "policy/networks/observation_normalizer.hpp"
#include "policy/trpo/gae.hpp"
#include "policy/trpo/trpo.hpp"
#include "sim/env.hpp"
#include "workers/training/step_threads.hpp"

namespace quadcrl::workers {

using EnvFactory = std::function<std::unique_ptr<sim::Env>()>;

// Maps a normalised action in [-1, 1] (clipped) onto the environment's bounds.
void to_env_action(const sim::EnvSpec& spec, const float* normalized, std::span<double> out);

struct Rollout {
  policy::PolicyBatch batch;            // advantages still empty
  std::vector<float> rewards;           // packed; 0 for padding
  std::vector<policy::StepEnd> ends;    // packed
  std::vector<std::uint8_t> is_pad;     // packed: bootstrap samples and tail padding
  Eigen::MatrixXd raw_observations;     // observation_size × env_steps, for the normaliser
  std::vector<double> episode_returns;  // one per completed episode
  std::vector<std::int64_t> episode_steps;
  std::int64_t env_steps = 0;
};

class RolloutCollector {
 public:
  // `threads` beyond the environment count are not started.
  RolloutCollector(const EnvFactory& make_env, int env_count, std::uint64_t seed, int threads = 1);

  const sim::EnvSpec& spec() const { return envs_.front()->spec(); }
  int env_count() const { return static_cast<int>(envs_.size()); }

  // Rolls out with actions sampled from π_θ until at least `min_steps` steps are taken and
  // every environment has finished its episode. `batch` (the trainer's update counter)
  // selects the batch's random streams.
  // The rollout stays owned by the collector until the next collect(); the caller may fill
  // its batch's advantages in place.
  Rollout& collect(const policy::GaussianPolicy<float>& policy, const float* theta,
                   const policy::ObservationNormalizer& normalizer, std::int64_t min_steps, std::uint64_t batch);
  const Rollout& last() const { return rollout_; }

 private:
  void reserve(std::int64_t min_steps, int obs_size, int act_size);
  void pack(int obs_size, int act_size);

  std::vector<std::unique_ptr<sim::Env>> envs_;
  std::uint64_t seed_;
  std::vector<std::uint64_t> episodes_started_;  // in this batch
  std::mt19937_64 rng_;
  std::normal_distribution<float> normal_{0.0f, 1.0f};
  // Per-environment sequences, flat: observation (normalised), action, reward, end, pad.
  struct Sequence {
    std::vector<float> observations, actions, rewards;
    std::vector<policy::StepEnd> ends;
    std::vector<std::uint8_t> pads, starts;
    std::vector<double> raw_observations;
    std::size_t length() const { return rewards.size(); }
  };
  std::vector<Sequence> sequences_;
  // The step loop's state, sized by the first collect() and reused.
  struct StepState {
    Eigen::MatrixXd obs;          // raw, one column per environment
    policy::Matrix<float> input;  // normalised
    std::vector<float> continues, action;
    std::vector<double> env_action, episode_return;  // env_action: action size × environments
    std::vector<std::int64_t> episode_length;
    std::vector<bool> active;
    policy::PolicyCache<float> cache;
    policy::RecurrentState<float> recurrent;
    std::vector<sim::StepResult> results;  // of the time step's environment steps
  };
  StepState step_;
  Rollout rollout_;
  StepThreads threads_;  // last: its helpers stop before the state they step
};

}  // namespace quadcrl::workers
