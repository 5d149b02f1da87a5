// Behaviour cloning, the supervised half of a warm start from demonstrations (thesis §5.5.2's
// outlook: "hybrid techniques that utilize the supervised training data"): the Gaussian
// policy's mean action regressed on demonstrated actions, Σ w·‖μ_θ(o) − a‖² / Σ w, by L-BFGS
// (as the value fit). For the LSTM policy the loss runs over the demonstration's sequences
// from a zero state, as a rollout's episodes start, with backpropagation through time.
// σ is not cloned: its parameters get no gradient, so a clone keeps the policy's initial
// exploration (a fresh softplus head's σ moves only as far as the trunk under it moves).
#pragma once

#include <span>
#include <vector>

#include "policy/networks/gaussian_policy.hpp"
#include "policy/networks/lbfgs_fit.hpp"

namespace quadcrl::policy {

// Demonstrated observations (as the policy sees them: normalised) and actions (normalised
// units), packed like a rollout's batch (network.hpp): one sequence per demonstration
// episode, padding weighted 0.
struct DemonstrationBatch {
  Matrix<float> observations;  // observation_size × steps·batch
  Matrix<float> actions;       // action_size × steps·batch
  int steps = 0, batch = 0;
  std::vector<float> continues, weights;
};

struct CloningConfig {
  // L-BFGS iterations. On 8,000 samples of the scripted pilot's hover: the mean squared error
  // 0.0025 after 50, 0.0015 after 200 (from 0.051), the LSTM's 50 taking 3.8 s, its 200 22 s.
  int max_iterations = 50;
  int bptt_truncation = 0;  // 0: through whole sequences
  void validate() const;    // throws std::invalid_argument naming the field
};

using CloningStats = FitStats;  // the weighted mean squared action error

// The loss at θ (no gradient): what a clone is judged by on held-out demonstrations.
double mean_action_error(const GaussianPolicy<float>& policy, const float* theta, const DemonstrationBatch& batch);

// Runs L-BFGS on θ in place and keeps the best θ it evaluated (a line search that cannot make
// progress ends the fit early).
CloningStats clone_mean_action(const GaussianPolicy<float>& policy, std::span<float> theta, const DemonstrationBatch& batch,
                               const CloningConfig& config);

}  // namespace quadcrl::policy
