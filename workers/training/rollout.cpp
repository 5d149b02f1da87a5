#include "workers/training/rollout.hpp"

#include <algorithm>
#include <stdexcept>

#include "sim/env_factory.hpp"

namespace quadcrl::workers {

namespace {

std::uint64_t splitmix64(std::uint64_t x) {
  x += 0x9e3779b97f4a7c15ULL;
  x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ULL;
  x = (x ^ (x >> 27)) * 0x94d049bb133111ebULL;
  return x ^ (x >> 31);
}

// A well-mixed seed for stream `stream` of batch `batch` under `seed`: distinct (stream,
// batch) pairs give unrelated streams (a collision has probability 2⁻⁶⁴).
std::uint64_t stream_seed(std::uint64_t seed, std::uint64_t stream, std::uint64_t batch) {
  return splitmix64(splitmix64(splitmix64(seed) ^ batch) ^ stream);
}

// Stream 0 of a batch is its exploration noise; stream 1 + env · 2³² + k is the reset seed
// of that environment's k-th episode in the batch.
constexpr std::uint64_t kNoiseStream = 0;
std::uint64_t episode_stream(int env, std::uint64_t episode) { return 1 + (static_cast<std::uint64_t>(env) << 32) + episode; }

}  // namespace

void to_env_action(const sim::EnvSpec& spec, const float* normalized, std::span<double> out) {
  for (int j = 0; j < spec.action_size; ++j) {
    const double a = std::clamp(static_cast<double>(normalized[j]), -1.0, 1.0);
    out[j] = spec.action_low[j] + 0.5 * (a + 1.0) * (spec.action_high[j] - spec.action_low[j]);
  }
}

RolloutCollector::RolloutCollector(const EnvFactory& make_env, int env_count, std::uint64_t seed, int threads)
    : seed_(seed),
      episodes_started_(env_count, 0),
      sequences_(env_count),
      threads_(std::min(threads, std::max(env_count, 1)), sim::begin_simulation_thread, sim::end_simulation_thread) {
  if (env_count < 1 || env_count > 4096) throw std::invalid_argument("rollout: environments per worker must be in [1, 4096]");
  for (int e = 0; e < env_count; ++e) envs_.push_back(make_env());
}

Rollout& RolloutCollector::collect(const policy::GaussianPolicy<float>& policy, const float* theta,
                                   const policy::ObservationNormalizer& normalizer, std::int64_t min_steps, std::uint64_t batch) {
  const sim::EnvSpec& spec = this->spec();
  const int obs_size = spec.observation_size, act_size = spec.action_size, n_envs = env_count();
  if (policy.spec().observation_size != obs_size || policy.spec().action_size != act_size)
    throw std::invalid_argument("rollout: the policy does not fit the task's observation and action sizes");

  reserve(min_steps, obs_size, act_size);
  rng_.seed(stream_seed(seed_, kNoiseStream, batch));
  normal_.reset();  // it may hold a cached second variate of the previous batch
  std::fill(episodes_started_.begin(), episodes_started_.end(), 0);

  // The loop's state lives in step_ (sized once, then reused), under its usual names.
  auto& [obs, input, continues, noise, env_action, episode_return, episode_length, active, cache, state, results] = step_;
  obs.resize(obs_size, n_envs);
  input.resize(obs_size, n_envs);
  continues.assign(n_envs, 0.0f);
  noise.resize(act_size);
  env_action.resize(static_cast<std::size_t>(act_size) * n_envs);
  episode_return.assign(n_envs, 0.0);
  episode_length.assign(n_envs, 0);
  active.assign(n_envs, true);
  results.resize(n_envs);
  auto start_episode = [&](int e) {
    const std::uint64_t episode_seed = stream_seed(seed_, episode_stream(e, episodes_started_[e]++), batch);
    envs_[e]->reset(episode_seed, {obs.col(e).data(), static_cast<std::size_t>(obs_size)});
    continues[e] = 0.0f;
    episode_return[e] = 0.0;
    episode_length[e] = 0;
  };
  for (int e = 0; e < n_envs; ++e) start_episode(e);
  // The environments' steps are the only part on several threads: each thread steps a
  // fixed slice of them, and everything that draws noise or records runs before or after,
  // in environment order, so a batch does not depend on the thread count.
  auto step_slice = [&](int slice) {
    const int slices = threads_.size();
    for (int e = slice * n_envs / slices; e < (slice + 1) * n_envs / slices; ++e) {
      if (!active[e]) continue;
      results[e] =
          envs_[e]->step({env_action.data() + static_cast<std::size_t>(e) * act_size, static_cast<std::size_t>(act_size)},
                         {obs.col(e).data(), static_cast<std::size_t>(obs_size)});
    }
  };

  state.h.setZero(policy.spec().trunk_size, n_envs);
  state.c.setZero(policy.spec().trunk_size, n_envs);
  int active_count = n_envs;
  while (active_count > 0) {
    for (int e = 0; e < n_envs; ++e)
      normalizer.normalize({obs.col(e).data(), static_cast<std::size_t>(obs_size)},
                           {input.col(e).data(), static_cast<std::size_t>(obs_size)});
    policy.evaluate(theta, input, 1, n_envs, continues, &state, cache);
    policy.network().copy_final_state(cache.net, state);
    for (int e = 0; e < n_envs; ++e) {
      if (!active[e]) continue;
      Sequence& s = sequences_[e];
      s.observations.insert(s.observations.end(), input.col(e).data(), input.col(e).data() + obs_size);
      s.raw_observations.insert(s.raw_observations.end(), obs.col(e).data(), obs.col(e).data() + obs_size);
      s.starts.push_back(continues[e] == 0.0f);
      for (int j = 0; j < act_size; ++j) noise[j] = cache.mean(j, e) + cache.sigma(j, e) * normal_(rng_);
      s.actions.insert(s.actions.end(), noise.begin(), noise.end());
      to_env_action(spec, noise.data(),
                    {env_action.data() + static_cast<std::size_t>(e) * act_size, static_cast<std::size_t>(act_size)});
    }
    threads_.run(step_slice);
    for (int e = 0; e < n_envs; ++e) {
      if (!active[e]) continue;
      Sequence& s = sequences_[e];
      const sim::StepResult& r = results[e];
      continues[e] = 1.0f;
      s.rewards.push_back(static_cast<float>(r.reward));
      s.pads.push_back(0);
      s.ends.push_back(r.terminated  ? policy::StepEnd::kTerminated
                       : r.truncated ? policy::StepEnd::kTruncated
                                     : policy::StepEnd::kNone);
      ++rollout_.env_steps;
      episode_return[e] += r.reward;
      ++episode_length[e];
      if (!r.terminated && !r.truncated) continue;
      rollout_.episode_returns.push_back(episode_return[e]);
      rollout_.episode_steps.push_back(episode_length[e]);
      if (r.truncated) {  // the bootstrap sample: the observation the episode was cut at
        const std::size_t at = s.observations.size();
        s.observations.resize(at + obs_size);
        normalizer.normalize({obs.col(e).data(), static_cast<std::size_t>(obs_size)},
                             {s.observations.data() + at, static_cast<std::size_t>(obs_size)});
        s.actions.insert(s.actions.end(), act_size, 0.0f);
        s.rewards.push_back(0.0f);
        s.pads.push_back(1);
        s.starts.push_back(0);
        s.ends.push_back(policy::StepEnd::kNone);
      }
      if (rollout_.env_steps >= min_steps) {
        active[e] = false;
        --active_count;
      } else {
        start_episode(e);
      }
    }
  }
  pack(obs_size, act_size);
  return rollout_;
}

void RolloutCollector::reserve(std::int64_t min_steps, int obs_size, int act_size) {
  rollout_.episode_returns.clear();
  rollout_.episode_steps.clear();
  rollout_.env_steps = 0;
  // A share of the batch plus one whole episode, and a bootstrap sample per step at most.
  const auto share = static_cast<std::size_t>(2 * (min_steps / env_count() + spec().max_episode_steps + 1));
  for (Sequence& s : sequences_) {
    s.observations.clear();
    s.actions.clear();
    s.rewards.clear();
    s.ends.clear();
    s.pads.clear();
    s.starts.clear();
    s.raw_observations.clear();
    s.observations.reserve(share * obs_size);
    s.raw_observations.reserve(share * obs_size);
    s.actions.reserve(share * act_size);
    s.rewards.reserve(share);
    s.ends.reserve(share);
    s.pads.reserve(share);
    s.starts.reserve(share);
  }
}

void RolloutCollector::pack(int obs_size, int act_size) {
  const int n_envs = env_count();
  std::size_t steps = 0;
  for (const Sequence& s : sequences_) steps = std::max(steps, s.length());
  policy::PolicyBatch& b = rollout_.batch;
  b.steps = static_cast<int>(steps);
  b.batch = n_envs;
  const Eigen::Index n = static_cast<Eigen::Index>(steps) * n_envs;
  b.observations.setZero(obs_size, n);
  b.actions.setZero(act_size, n);
  b.continues.assign(n, 0.0f);
  b.weights.assign(n, 0.0f);
  b.advantages.assign(n, 0.0f);
  rollout_.rewards.assign(n, 0.0f);
  rollout_.ends.assign(n, policy::StepEnd::kNone);
  rollout_.is_pad.assign(n, 1);
  rollout_.raw_observations.resize(obs_size, rollout_.env_steps);
  Eigen::Index raw_column = 0;
  for (int e = 0; e < n_envs; ++e) {
    const Sequence& s = sequences_[e];
    std::size_t raw = 0;
    for (std::size_t t = 0; t < s.length(); ++t) {
      const Eigen::Index k = static_cast<Eigen::Index>(t) * n_envs + e;
      b.observations.col(k) = Eigen::Map<const Eigen::VectorXf>(s.observations.data() + t * obs_size, obs_size);
      b.actions.col(k) = Eigen::Map<const Eigen::VectorXf>(s.actions.data() + t * act_size, act_size);
      b.continues[k] = s.starts[t] ? 0.0f : 1.0f;
      b.weights[k] = s.pads[t] ? 0.0f : 1.0f;
      rollout_.rewards[k] = s.rewards[t];
      rollout_.ends[k] = s.ends[t];
      rollout_.is_pad[k] = s.pads[t];
      if (!s.pads[t]) {
        rollout_.raw_observations.col(raw_column++) =
            Eigen::Map<const Eigen::VectorXd>(s.raw_observations.data() + raw * obs_size, obs_size);
        ++raw;
      }
    }
  }
}

}  // namespace quadcrl::workers
