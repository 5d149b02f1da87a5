#include "workers/training/serial_trainer.hpp"

#include <malloc.h>

#include <chrono>
#include <cmath>
#include <limits>
#include <numeric>
#include <stdexcept>

#include "core/clock.hpp"

namespace quadcrl::workers {

namespace {

EnvFactory factory_for(const TrainerConfig& c) {
  return [task = c.task, env = c.env] { return sim::make_env(task, env); };
}

// The widths of a kind's default policy (lstm: 128 → 128, mlp: 64-64).
NetworkSizes default_sizes(policy::Trunk kind) {
  const policy::PolicySpec p = kind == policy::Trunk::kLstm ? policy::thesis_policy(1, 1) : policy::mlp_policy(1, 1);
  return {p.hidden_size, p.trunk_size};
}

int size_or(int size, int fallback) { return size > 0 ? size : fallback; }

// An update allocates and frees large buffers every batch (Eigen's GEMM packing blocks, the
// L-BFGS history, the passes' caches). By default glibc maps blocks over 128 KiB anew and
// trims the heap's freed top, so each update faulted its memory in again page by page,
// which slowed LSTM jobs down (docs/benchmarks.md; a stalled sync worker keeps its peers
// waiting at the barriers). Keeping freed memory in the heap costs no more than the update's own peak.
// Process-wide and idempotent; forked workers inherit it.
void keep_freed_memory_for_the_next_update() {
  ::mallopt(M_MMAP_THRESHOLD, 32 << 20);  // glibc's maximum; a fixed value also ends its dynamic threshold
  ::mallopt(M_TRIM_THRESHOLD, std::numeric_limits<int>::max());
}

}  // namespace

void TrainerConfig::validate() const {
  if (batch_steps < 1 || batch_steps > 10'000'000) throw std::invalid_argument("batch_steps must be in [1, 10^7]");
  if (envs < 1 || envs > 1024) throw std::invalid_argument("envs must be in [1, 1024]");
  if (!(initial_sigma > 0.0 && initial_sigma <= 10.0)) throw std::invalid_argument("initial_sigma must be in (0, 10]");
  if (!(gae.gamma > 0 && gae.gamma <= 1) || !(gae.lambda >= 0 && gae.lambda <= 1))
    throw std::invalid_argument("gamma must be in (0, 1] and lambda in [0, 1]");
  if (!(reward_scale > 0 && std::isfinite(reward_scale))) throw std::invalid_argument("reward_scale must be > 0");
  for (const int size : {policy_sizes.hidden, policy_sizes.trunk, value_sizes.hidden, value_sizes.trunk})
    if (size < 0) throw std::invalid_argument("network sizes must be >= 0 (0: the default)");
  trpo.validate();
  value_fit.validate();
}

policy::PolicySpec policy_spec_for(policy::Trunk network, const sim::EnvSpec& spec, double initial_sigma) {
  policy::PolicySpec p = network == policy::Trunk::kLstm ? policy::thesis_policy(spec.observation_size, spec.action_size)
                                                         : policy::mlp_policy(spec.observation_size, spec.action_size);
  p.initial_sigma = initial_sigma;
  return p;
}

policy::NetworkSpec value_spec_for(const policy::PolicySpec& p) {
  return {p.trunk, p.observation_size, p.hidden_size, p.trunk_size, 1};
}

policy::PolicySpec policy_spec_for(const TrainerConfig& c, const sim::EnvSpec& spec) {
  policy::PolicySpec p = policy_spec_for(c.network, spec, c.initial_sigma);
  p.hidden_size = size_or(c.policy_sizes.hidden, p.hidden_size);
  p.trunk_size = size_or(c.policy_sizes.trunk, p.trunk_size);
  return p;
}

policy::NetworkSpec value_spec_for(const TrainerConfig& c, const policy::PolicySpec& p) {
  policy::NetworkSpec v = value_spec_for(p);
  if (c.value_network && *c.value_network != p.trunk) {  // another kind: its own default sizes
    const NetworkSizes sizes = default_sizes(*c.value_network);
    v.trunk = *c.value_network;
    v.hidden_size = sizes.hidden;
    v.trunk_size = sizes.trunk;
  }
  v.hidden_size = size_or(c.value_sizes.hidden, v.hidden_size);
  v.trunk_size = size_or(c.value_sizes.trunk, v.trunk_size);
  return v;
}

SerialTrainer::SerialTrainer(const TrainerConfig& config, std::optional<policy::Checkpoint> resume, policy::Reducer* reducer)
    : config_((config.validate(), config)),
      collector_(factory_for(config), config.envs, config.seed, config.rollout_threads),
      policy_(resume ? resume->policy : policy_spec_for(config, collector_.spec())),
      value_(resume ? resume->value : value_spec_for(config, policy_.spec())),
      normalizer_(collector_.spec().observation_size),
      reducer_(reducer) {
  keep_freed_memory_for_the_next_update();
  config_.value_fit.subsample = policy::value_subsample_for(value_.network().spec().trunk, config.value_fit.subsample);
  if (resume) {
    if (resume->task != config.task)
      throw std::invalid_argument("checkpoint was trained on '" + resume->task + "', not '" + config.task + "'");
    if (resume->policy.observation_size != collector_.spec().observation_size ||
        resume->policy.action_size != collector_.spec().action_size)
      throw std::invalid_argument("checkpoint's policy does not fit the task's sizes");
    theta_ = std::move(resume->theta);
    phi_ = std::move(resume->phi);
    normalizer_ = resume->normalizer;
    counters_ = resume->counters;
    return;
  }
  theta_.resize(policy_.parameter_count());
  phi_.resize(value_.parameter_count());
  policy_.initialize(theta_, config.seed);
  value_.initialize(phi_, config.seed + 1);
}

UpdateReport SerialTrainer::iterate() {
  UpdateReport report;
  // 1. Roll out.
  const SteadyClock::time_point start = SteadyClock::now();
  // The batch's random streams follow the update counter, which the checkpoint holds.
  Rollout& rollout =
      collector_.collect(policy_, theta_.data(), normalizer_, config_.batch_steps, static_cast<std::uint64_t>(counters_.updates));
  report.rollout_s = seconds_since(start);

  // 2. Advantages (GAE) and value targets.
  const SteadyClock::time_point update_start = SteadyClock::now();
  const std::vector<float> targets = estimate_advantages(rollout, rollout.batch.advantages);
  const policy::PolicyBatch& batch = rollout.batch;

  // 3. Policy step, 4. value fit.
  report.trpo = policy::trpo_update(policy_, theta_, batch, config_.trpo, reducer_, trpo_workspace_);
  value_full_.observations = batch.observations;
  value_full_.steps = batch.steps;
  value_full_.batch = batch.batch;
  value_full_.continues = batch.continues;
  value_full_.weights = batch.weights;
  value_full_.targets = targets;
  const SteadyClock::time_point value_start = SteadyClock::now();
  const int offset = static_cast<int>(counters_.updates % config_.value_fit.subsample);  // every window in turn
  policy::fit_batch(value_full_, value_pass_, config_.value_fit, offset, value_fit_batch_);
  const policy::ValueFitStats fit = value_.fit(phi_, value_fit_batch_, config_.value_fit, reducer_);
  report.value_fit_s = seconds_since(value_start);
  report.value_loss = fit.loss_after;
  report.value_evaluations = fit.evaluations;
  if (config_.normalize_observations) normalizer_.update(rollout.raw_observations, reducer_);
  report.update_s = seconds_since(update_start);

  // 5. Log.
  report_batch(rollout, report);
  const double elapsed = seconds_since(start);
  counters_.wall_s += elapsed;
  report.counters = counters_;
  report.steps_per_s = static_cast<double>(report.batch_steps) / elapsed;
  return report;
}

void SerialTrainer::report_batch(const Rollout& rollout, UpdateReport& report) {
  // Episodes, Σ return, Σ episode steps, env steps.
  double sums[4] = {static_cast<double>(rollout.episode_returns.size()),
                    std::accumulate(rollout.episode_returns.begin(), rollout.episode_returns.end(), 0.0),
                    std::accumulate(rollout.episode_steps.begin(), rollout.episode_steps.end(), 0.0),
                    static_cast<double>(rollout.env_steps)};
  if (reducer_) reducer_->sum(sums);
  report.mean_return = sums[1] / sums[0];
  report.mean_episode_s = sums[2] / sums[0] * collector_.spec().control_period_s;
  report.batch_steps = static_cast<std::int64_t>(sums[3]);
  counters_.env_steps += report.batch_steps;
  counters_.updates += 1;
  counters_.episodes += static_cast<std::int64_t>(sums[0]);
}

std::vector<float> SerialTrainer::estimate_advantages(const Rollout& rollout, std::vector<float>& batch_advantages) {
  const policy::PolicyBatch& b = rollout.batch;
  const std::size_t n = b.weights.size();
  batch_advantages.assign(n, 0.0f);
  std::vector<float> values(n);
  value_.predict(phi_.data(), b.observations, b.steps, b.batch, b.continues, values, value_pass_);
  std::vector<float> targets(n, 0.0f);
  std::vector<double> rewards, v, bootstrap, advantages, returns;
  std::vector<policy::StepEnd> ends;
  std::vector<std::size_t> index;
  for (int e = 0; e < b.batch; ++e) {
    rewards.clear(), v.clear(), bootstrap.clear(), ends.clear(), index.clear();
    for (int t = 0; t < b.steps; ++t) {
      const std::size_t k = static_cast<std::size_t>(t) * b.batch + e;
      if (rollout.is_pad[k]) continue;
      rewards.push_back(config_.reward_scale * rollout.rewards[k]);
      v.push_back(values[k]);
      ends.push_back(rollout.ends[k]);
      // A truncated step is followed by its bootstrap sample in the same sequence.
      bootstrap.push_back(rollout.ends[k] == policy::StepEnd::kTruncated ? values[k + b.batch] : 0.0);
      index.push_back(k);
    }
    advantages.resize(rewards.size());
    returns.resize(rewards.size());
    policy::generalized_advantages(rewards, v, bootstrap, ends, config_.gae, advantages, returns);
    for (std::size_t j = 0; j < index.size(); ++j) {
      batch_advantages[index[j]] = static_cast<float>(advantages[j]);
      targets[index[j]] = static_cast<float>(config_.lambda_returns ? advantages[j] + v[j] : returns[j]);
    }
  }
  policy::normalize_weighted(batch_advantages, b.weights, reducer_);
  return targets;
}

policy::Checkpoint SerialTrainer::checkpoint() const {
  return {config_.task, policy_.spec(), value_.network().spec(), theta_, phi_, normalizer_, counters_};
}

}  // namespace quadcrl::workers
