// A learned policy flying a task: the checkpoint's θ and normaliser behind the
// sim::Controller interface, acting with the Gaussian's mean (no exploration noise) and
// carrying the LSTM state from step to step. Not thread-safe; act() does not allocate.
#pragma once

#include <vector>

#include "policy/checkpoint.hpp"
#include "sim/controller.hpp"
#include "sim/env.hpp"

namespace quadcrl::workers {

class PolicyController final : public sim::Controller {
 public:
  // Throws std::invalid_argument if the checkpoint's policy does not fit `spec`.
  PolicyController(policy::Checkpoint checkpoint, const sim::EnvSpec& spec);

  void reset(std::uint64_t seed) override;
  void act(std::span<const double> observation, std::span<double> action) override;

 private:
  policy::Checkpoint checkpoint_;
  sim::EnvSpec spec_;
  policy::GaussianPolicy<float> policy_;
  policy::PolicyCache<float> cache_;
  policy::RecurrentState<float> state_;
  policy::Matrix<float> input_;
  std::vector<float> keep_{0.0f};
  std::vector<float> mean_;
};

}  // namespace quadcrl::workers
