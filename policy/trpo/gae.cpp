#include "policy/trpo/gae.hpp"

#include <cmath>
#include <stdexcept>

namespace quadcrl::policy {

void generalized_advantages(std::span<const double> rewards, std::span<const double> values, std::span<const double> bootstrap,
                            std::span<const StepEnd> ends, const GaeConfig& config, std::span<double> advantages,
                            std::span<double> returns) {
  const std::size_t n = rewards.size();
  if (values.size() != n || bootstrap.size() != n || ends.size() != n || advantages.size() != n || returns.size() != n)
    throw std::invalid_argument("generalized_advantages: all arrays must have the same length");
  if (n > 0 && ends[n - 1] == StepEnd::kNone)
    throw std::invalid_argument("generalized_advantages: the last step does not end an episode");
  double next_advantage = 0.0, next_return = 0.0;
  for (std::size_t k = n; k-- > 0;) {
    double next_value = 0.0;
    switch (ends[k]) {
      case StepEnd::kNone:
        next_value = values[k + 1];
        break;
      case StepEnd::kTerminated:
        next_advantage = next_return = 0.0;
        break;
      case StepEnd::kTruncated:
        next_value = bootstrap[k];
        next_advantage = 0.0;
        next_return = bootstrap[k];
        break;
    }
    const double delta = rewards[k] + config.gamma * next_value - values[k];
    advantages[k] = next_advantage = delta + config.gamma * config.lambda * next_advantage;
    returns[k] = next_return = rewards[k] + config.gamma * next_return;
  }
}

void normalize_weighted(std::span<float> values, std::span<const float> weights, Reducer* reducer) {
  double w = 0, moments[2] = {0, 0};  // Σ w·x, Σ w·x², then their means
  for (std::size_t k = 0; k < values.size(); ++k) {
    w += weights[k];
    moments[0] += weights[k] * values[k];
    moments[1] += weights[k] * static_cast<double>(values[k]) * values[k];
  }
  for (double& m : moments) m = w > 0 ? m / w : 0.0;
  if (weighted_mean(reducer, moments, w) <= 0) return;
  const double mean = moments[0], sd = std::sqrt(std::max(moments[1] - mean * mean, 0.0)) + 1e-8;
  for (float& v : values) v = static_cast<float>((v - mean) / sd);
}

}  // namespace quadcrl::policy
