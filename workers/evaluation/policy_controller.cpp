#include "workers/evaluation/policy_controller.hpp"

#include <stdexcept>

#include "workers/training/rollout.hpp"

namespace quadcrl::workers {

PolicyController::PolicyController(policy::Checkpoint checkpoint, const sim::EnvSpec& spec)
    : checkpoint_(std::move(checkpoint)), spec_(spec), policy_(checkpoint_.policy) {
  if (checkpoint_.policy.observation_size != spec.observation_size || checkpoint_.policy.action_size != spec.action_size)
    throw std::invalid_argument(
        "policy trained on '" + checkpoint_.task + "' (" + std::to_string(checkpoint_.policy.observation_size) +
        " observations, " + std::to_string(checkpoint_.policy.action_size) + " actions) does not fit task '" + spec.name + "'");
  input_.resize(spec.observation_size, 1);
  mean_.resize(spec.action_size);
  reset(0);
}

void PolicyController::reset(std::uint64_t) {
  state_.h.setZero(checkpoint_.policy.trunk_size, 1);
  state_.c.setZero(checkpoint_.policy.trunk_size, 1);
  keep_[0] = 0.0f;
}

void PolicyController::act(std::span<const double> observation, std::span<double> action) {
  checkpoint_.normalizer.normalize(observation, {input_.data(), static_cast<std::size_t>(input_.rows())});
  policy_.evaluate(checkpoint_.theta.data(), input_, 1, 1, keep_, &state_, cache_);
  policy_.network().copy_final_state(cache_.net, state_);
  keep_[0] = 1.0f;
  for (int j = 0; j < spec_.action_size; ++j) mean_[j] = cache_.mean(j, 0);
  to_env_action(spec_, mean_.data(), action);
}

}  // namespace quadcrl::workers
