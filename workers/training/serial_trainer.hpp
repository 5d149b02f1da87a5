// The serial trainer: one process, one policy, the loop of thesis Algorithm 2 —
// roll out a batch, estimate advantages with GAE, take a TRPO step, fit the value function
// by L-BFGS, log. It is the readable reference the concurrent modes are tested against.
// Not thread-safe.
#pragma once

#include <cstdint>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "policy/checkpoint.hpp"
#include "policy/networks/value_function.hpp"
#include "policy/trpo/gae.hpp"
#include "policy/trpo/trpo.hpp"
#include "sim/env_factory.hpp"
#include "workers/training/rollout.hpp"

namespace quadcrl::workers {

// Widths of a network's dense layer and of its trunk (the LSTM or the second dense layer);
// 0: the default (see policy_spec_for, value_spec_for).
struct NetworkSizes {
  int hidden = 0, trunk = 0;
};

struct TrainerConfig {
  std::string task = "hover";
  sim::EnvOptions env;
  policy::Trunk network = policy::Trunk::kLstm;  // lstm: the thesis's network; mlp: 64-64
  NetworkSizes policy_sizes;
  std::optional<policy::Trunk> value_network;  // none: the policy's kind (the thesis's value net mirrors the policy)
  NetworkSizes value_sizes;
  std::uint64_t seed = 1;
  std::int64_t batch_steps = 5000;
  int envs = 8;             // environments stepped together per worker
  int rollout_threads = 1;  // threads stepping them
  double initial_sigma = 0.5;
  policy::GaeConfig gae;
  policy::TrpoConfig trpo;
  policy::ValueFitConfig value_fit;
  bool lambda_returns = false;  // value targets: Monte-Carlo returns (thesis) or λ-returns
  // Off: the normaliser gathers no statistics and so passes observations through unchanged.
  bool normalize_observations = true;
  double reward_scale = 1.0;  // rewards are multiplied by it before GAE; reported returns are not

  void validate() const;  // throws std::invalid_argument naming the field
};

struct UpdateReport {
  policy::TrainingCounters counters;  // after this update
  double mean_return = 0.0;           // episodes completed in this batch
  double mean_episode_s = 0.0;
  std::int64_t batch_steps = 0;
  double value_loss = 0.0;
  int value_evaluations = 0;  // L-BFGS evaluations of the value fit
  double rollout_s = 0.0, update_s = 0.0, value_fit_s = 0.0;
  double steps_per_s = 0.0;  // env steps of this batch over its wall time
  policy::TrpoStats trpo;
};

class SerialTrainer {
 public:
  // Starts from fresh parameters, or resumes from `resume` (θ, φ, normaliser, counters):
  // exactly, since the update counter selects each batch's random streams (see rollout.hpp)
  // and no other state outlives an update.
  // With a reducer it is one worker of a sync group: its batch is its part of the group's,
  // every quantity of the update is reduced over the group, and the report and counters
  // describe the whole group's batch.
  explicit SerialTrainer(const TrainerConfig& config, std::optional<policy::Checkpoint> resume = std::nullopt,
                         policy::Reducer* reducer = nullptr);

  UpdateReport iterate();  // one batch and one update
  policy::Checkpoint checkpoint() const;

  // The parameters and normaliser it trains (an asynchronous worker loads the shared ones
  // here before each iteration and pushes the change afterwards).
  std::span<float> theta() { return theta_; }
  std::span<float> phi() { return phi_; }
  policy::ObservationNormalizer& normalizer() { return normalizer_; }
  // Raw observations of the last batch (observation_size × env steps).
  const Eigen::MatrixXd& last_batch_observations() const { return collector_.last().raw_observations; }
  const policy::TrainingCounters& counters() const { return counters_; }
  // A worker numbers its batches by its job's update counter, not its own: a resumed job or a
  // respawned worker then continues the job's random streams instead of replaying its first
  // ones, and a sync group resumes exactly.
  void set_update_counter(std::int64_t updates) { counters_.updates = updates; }
  const TrainerConfig& config() const { return config_; }

 private:
  // Writes the normalised advantages of every packed sample (into `advantages`, which may be
  // the rollout's own batch.advantages: only weights, rewards and values are read) and
  // returns the value targets.
  std::vector<float> estimate_advantages(const Rollout& rollout, std::vector<float>& advantages);
  // Episode statistics and counters of this batch (of the group's batch with a reducer).
  void report_batch(const Rollout& rollout, UpdateReport& report);

  TrainerConfig config_;
  RolloutCollector collector_;
  policy::GaussianPolicy<float> policy_;
  policy::ValueFunction value_;
  policy::TrpoWorkspace trpo_workspace_;
  policy::NetworkCache<float> value_pass_;  // V over the batch at φ before the fit
  policy::ValueBatch value_full_, value_fit_batch_;
  std::vector<float> theta_, phi_;
  policy::ObservationNormalizer normalizer_;
  policy::TrainingCounters counters_;
  policy::Reducer* reducer_;
};

// Policy and value architectures for a task's sizes: the kind's defaults (lstm: 128 → 128,
// mlp: 64-64) and a value network that mirrors the policy's.
policy::PolicySpec policy_spec_for(policy::Trunk network, const sim::EnvSpec& spec, double initial_sigma);
policy::NetworkSpec value_spec_for(const policy::PolicySpec& policy);
// The same with the configuration's kinds and sizes: a size of 0 is the kind's default, or,
// for a value network of the policy's kind, the policy's size.
policy::PolicySpec policy_spec_for(const TrainerConfig& config, const sim::EnvSpec& spec);
policy::NetworkSpec value_spec_for(const TrainerConfig& config, const policy::PolicySpec& policy);

}  // namespace quadcrl::workers
