#include "workers/training/rollout.hpp"

#include <gtest/gtest.h>

#include "sim/cartpole/cartpole.hpp"
#include "sim/env_factory.hpp"
#include "test/allocation_counter.hpp"

namespace quadcrl::workers {
namespace {

TEST(Rollout, PacksWholeEpisodesWithBootstrapSamplesAfterTruncation) {
  sim::CartPoleConfig short_episodes;
  short_episodes.max_episode_steps = 30;  // many truncations
  RolloutCollector collector([&] { return std::make_unique<sim::CartPole>(short_episodes); }, 3, 7);
  policy::GaussianPolicy<float> policy(policy::thesis_policy(4, 1));
  std::vector<float> theta(policy.parameter_count());
  policy.initialize(theta, 1);
  policy::ObservationNormalizer normalizer(4);
  const Rollout& r = collector.collect(policy, theta.data(), normalizer, 200, 0);

  EXPECT_GE(r.env_steps, 200);
  const auto& b = r.batch;
  ASSERT_EQ(b.batch, 3);
  std::int64_t real = 0, truncations = 0, bootstraps = 0, starts = 0;
  for (int e = 0; e < b.batch; ++e) {
    bool expect_start = true;
    for (int t = 0; t < b.steps; ++t) {
      const std::size_t k = static_cast<std::size_t>(t) * b.batch + e;
      const bool pad = r.is_pad[k];
      EXPECT_EQ(b.weights[k], pad ? 0.0f : 1.0f);
      if (pad) {
        expect_start = true;
        continue;
      }
      ++real;
      EXPECT_EQ(b.continues[k] == 0.0f, expect_start) << "env " << e << " step " << t;
      starts += expect_start;
      expect_start = r.ends[k] != policy::StepEnd::kNone;
      if (r.ends[k] == policy::StepEnd::kTruncated) {
        ++truncations;
        // The next sample holds the bootstrap observation, weight 0.
        ASSERT_LT(t + 1, b.steps);
        EXPECT_TRUE(r.is_pad[k + b.batch]);
        ++bootstraps;
      }
    }
  }
  EXPECT_EQ(real, r.env_steps);
  EXPECT_EQ(r.raw_observations.cols(), r.env_steps);
  EXPECT_EQ(starts, static_cast<std::int64_t>(r.episode_returns.size()));
  EXPECT_GT(truncations, 0);
  EXPECT_EQ(bootstraps, truncations);
}

// A batch depends on the seed and its index only: no random state carries from one batch to
// the next (what makes a resumed run exact).
TEST(Rollout, SameSeedAndIndexSameBatch) {
  auto make = [] { return RolloutCollector([] { return sim::make_env("hover", {}); }, 2, 11); };
  RolloutCollector a = make(), b = make();
  policy::GaussianPolicy<float> policy(policy::mlp_policy(8, 2));
  std::vector<float> theta(policy.parameter_count());
  policy.initialize(theta, 1);
  policy::ObservationNormalizer normalizer(8);
  const Rollout& ra = a.collect(policy, theta.data(), normalizer, 300, 3);
  const Rollout& rb = b.collect(policy, theta.data(), normalizer, 300, 3);
  EXPECT_EQ(ra.batch.observations, rb.batch.observations);
  EXPECT_EQ(ra.batch.actions, rb.batch.actions);
  EXPECT_EQ(ra.rewards, rb.rewards);
  a.collect(policy, theta.data(), normalizer, 300, 4);
  // Other noise, another initial state (the first samples: the batches' sizes may differ).
  EXPECT_NE(ra.batch.actions.col(0), rb.batch.actions.col(0));
  EXPECT_NE(ra.batch.observations.col(0), rb.batch.observations.col(0));
  a.collect(policy, theta.data(), normalizer, 300, 3);
  EXPECT_EQ(ra.batch.actions, rb.batch.actions);
  EXPECT_EQ(ra.rewards, rb.rewards);
}

// Threads step slices of the environments; noise and records stay in environment order, so
// the batch is the same whatever the thread count — on the pole-free task too, whose pole
// collides with its platform (ODE's collision runs on every thread).
TEST(Rollout, TheBatchIsTheSameOnAnyNumberOfThreads) {
  for (const char* task : {"hover", "pole-free"}) {
    sim::EnvOptions short_episodes;
    short_episodes.episode_s = 4.0;
    auto make = [&](int threads) { return RolloutCollector([&] { return sim::make_env(task, short_episodes); }, 5, 3, threads); };
    RolloutCollector one = make(1), two = make(2), five = make(5), more = make(9);
    const sim::EnvSpec& spec = one.spec();
    policy::GaussianPolicy<float> policy(policy::mlp_policy(spec.observation_size, spec.action_size));
    std::vector<float> theta(policy.parameter_count());
    policy.initialize(theta, 2);
    policy::ObservationNormalizer normalizer(spec.observation_size);
    const Rollout& expected = one.collect(policy, theta.data(), normalizer, 500, 1);
    for (RolloutCollector* other : {&two, &five, &more}) {
      const Rollout& r = other->collect(policy, theta.data(), normalizer, 500, 1);
      EXPECT_EQ(r.batch.observations, expected.batch.observations) << task;
      EXPECT_EQ(r.batch.actions, expected.batch.actions) << task;
      EXPECT_EQ(r.rewards, expected.rewards) << task;
      EXPECT_EQ(r.ends, expected.ends) << task;
      EXPECT_EQ(r.episode_returns, expected.episode_returns) << task;
      EXPECT_EQ(r.env_steps, expected.env_steps) << task;
    }
  }
}

// A cart-pole whose first step throws, as physics that fails, and whose later steps end the
// episode (so a collector that lost the error still finishes, and the test says so).
class FailingCartPole final : public sim::Env {
 public:
  const sim::EnvSpec& spec() const override { return cartpole_.spec(); }
  void reset(std::uint64_t seed, std::span<double> observation) override { cartpole_.reset(seed, observation); }
  sim::StepResult step(std::span<const double>, std::span<double>) override {
    if (!failed_) {
      failed_ = true;
      throw std::runtime_error("physics failed");
    }
    sim::StepResult r;
    r.terminated = true;
    return r;
  }

 private:
  sim::CartPole cartpole_{sim::CartPoleConfig{}};
  bool failed_ = false;
};

// An environment that throws on another thread: the caller gets its error.
TEST(Rollout, AnEnvironmentsErrorOnAHelperThreadReachesTheCaller) {
  int made = 0;
  RolloutCollector collector(
      [&]() -> std::unique_ptr<sim::Env> {
        if (++made == 2) return std::make_unique<FailingCartPole>();  // stepped by the helper thread
        return std::make_unique<sim::CartPole>(sim::CartPoleConfig{});
      },
      2, 7, 2);
  policy::GaussianPolicy<float> policy(policy::mlp_policy(4, 1));
  std::vector<float> theta(policy.parameter_count());
  policy.initialize(theta, 1);
  policy::ObservationNormalizer normalizer(4);
  try {
    collector.collect(policy, theta.data(), normalizer, 100, 0);
    ADD_FAILURE() << "no error";
  } catch (const std::runtime_error& e) {
    EXPECT_STREQ(e.what(), "physics failed");
  }
}

// Steady state: after a first batch, the next of the same shape (the same batch index again:
// the same episodes) allocates nothing — no policy step, environment step, episode restart or
// packing — on one thread or several.
TEST(Rollout, CollectAllocatesNothingOnceSized) {
  for (int threads : {1, 3}) {
    sim::EnvOptions short_hover;
    short_hover.episode_s = 5.0;  // 100-step episodes
    RolloutCollector collector([&] { return sim::make_env("hover", short_hover); }, 8, 5, threads);
    const sim::EnvSpec& spec = collector.spec();
    const policy::GaussianPolicy<float> policy(policy::thesis_policy(spec.observation_size, spec.action_size));
    std::vector<float> theta(policy.parameter_count());
    policy.initialize(theta, 1);
    const policy::ObservationNormalizer normalizer(spec.observation_size);
    const Rollout& first = collector.collect(policy, theta.data(), normalizer, 1600, 0);
    const int steps = first.batch.steps;
    const std::int64_t env_steps = first.env_steps;
    EXPECT_EQ(quadcrl::testing::allocations_during([&] { collector.collect(policy, theta.data(), normalizer, 1600, 0); }), 0);
    EXPECT_EQ(collector.last().batch.steps, steps);
    EXPECT_EQ(collector.last().env_steps, env_steps);
  }
}

TEST(ToEnvAction, MapsTheUnitBoxOntoTheBoundsAndClips) {
  sim::EnvSpec spec;
  spec.action_size = 1;
  spec.action_low = {-3.0};
  spec.action_high = {1.0};
  double out[1];
  const float a[3] = {-1.0f, 0.5f, 7.0f};
  to_env_action(spec, &a[0], out);
  EXPECT_DOUBLE_EQ(out[0], -3.0);
  to_env_action(spec, &a[1], out);
  EXPECT_DOUBLE_EQ(out[0], 0.0);
  to_env_action(spec, &a[2], out);
  EXPECT_DOUBLE_EQ(out[0], 1.0);
}

}  // namespace
}  // namespace quadcrl::workers
