// One TRPO policy update (Schulman et al. 2015, Appendix C): the natural-gradient direction
// by conjugate gradient on F x = g with exact Fisher-vector products, scaled to the KL
// radius δ, then a backtracking line search that accepts the first step whose surrogate
// improves and whose mean KL stays within δ — or no step at all.
#pragma once

#include <span>
#include <vector>

#include "policy/networks/gaussian_policy.hpp"
#include "policy/trpo/conjugate_gradient.hpp"
#include "policy/trpo/reducer.hpp"

namespace quadcrl::policy {

// Defaults: δ = 0.01, 10 CG iterations and damping 0.1 as in Schulman et al. (2015) and the
// trpo_mpi reference; backtracking by halves for up to 10 steps.
struct TrpoConfig {
  double max_kl = 0.01;
  int cg_iterations = 10;
  double cg_damping = 0.1;
  int line_search_steps = 10;
  double backtrack_ratio = 0.5;
  // Fisher-vector products on every k-th sequence only (5 as trpo_mpi's every 5th sample); 1 = all.
  int fisher_subsample = 5;
  // Truncated backpropagation through time for the policy gradient (0: whole episodes). The
  // Fisher-vector products stay exact (untruncated) so F remains symmetric.
  int bptt_truncation = 0;

  void validate() const;  // throws std::invalid_argument
};

// A batch packed time-major (see network.hpp), in normalised observation and action units.
struct PolicyBatch {
  Matrix<float> observations;  // observation_size × steps·batch
  Matrix<float> actions;       // action_size × steps·batch (as sampled, before clipping)
  int steps = 0, batch = 0;
  std::vector<float> continues;   // 0 at episode starts, 1 where the episode goes on
  std::vector<float> weights;     // 1 for real steps, 0 for padding
  std::vector<float> advantages;  // normalised
};

struct TrpoStats {
  double surrogate_gain = 0.0;  // L(θ_new) − L(θ_old)
  double expected_gain = 0.0;   // gᵀ step of the accepted (or full) step
  double kl = 0.0;              // mean KL(old ‖ new) of the accepted step
  double entropy = 0.0;         // mean entropy of the old policy
  double step_fraction = 0.0;   // 1, 1/2, 1/4 ... of the full step; 0 if rejected
  bool accepted = false;
  int cg_iterations = 0;
  int fisher_products = 0;
  double gradient_s = 0.0, fisher_s = 0.0, line_search_s = 0.0;
};

// The buffers of an update, sized by the first and reused: the next update on a batch of
// the same shape allocates nothing (it runs once per batch, between allocation-free rollouts).
struct TrpoWorkspace {
  PolicyCache<float> old, fisher, trial;  // at θ_old, on the Fisher batch, at a line-search trial
  std::vector<float> old_log_prob, log_prob, kl;
  Vector<float> g, v32, fv32, theta_old, candidate;  // candidate: the line search's trial θ
  Eigen::VectorXd gradient, full_step;
  CgResult cg;
  PolicyBatch subsample;  // the Fisher subsample
};

// Updates θ in place. The old policy is θ as passed in. With a reducer, `batch` is this
// worker's part of the batch and every worker takes the same step: the one a serial update
// on the concatenated batch would take, up to float rounding. With a Fisher subsample, each
// worker subsamples its own part.
TrpoStats trpo_update(const GaussianPolicy<float>& policy, std::span<float> theta, const PolicyBatch& batch,
                      const TrpoConfig& config, Reducer* reducer, TrpoWorkspace& workspace);
// The same with a workspace of its own, for a single update.
TrpoStats trpo_update(const GaussianPolicy<float>& policy, std::span<float> theta, const PolicyBatch& batch,
                      const TrpoConfig& config, Reducer* reducer = nullptr);

// Every k-th sequence of `batch`, repacked into `out` (the Fisher subsample); k ≤ 1 copies it whole.
void every_kth_sequence(const PolicyBatch& batch, int k, PolicyBatch& out);
PolicyBatch every_kth_sequence(const PolicyBatch& batch, int k);

}  // namespace quadcrl::policy
