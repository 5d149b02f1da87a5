// The value function V_φ: a Network with one linear output, fitted to Monte-Carlo (or λ-)
// returns by L-BFGS (LBFGSpp), a bounded number of iterations per update (thesis §4.5.2).
// φ is a flat float vector owned by the caller. Immutable after construction.
#pragma once

#include <span>
#include <vector>

#include "policy/networks/lbfgs_fit.hpp"
#include "policy/networks/network.hpp"
#include "policy/trpo/reducer.hpp"

namespace quadcrl::policy {

struct ValueBatch {
  Matrix<float> observations;
  int steps = 0, batch = 0;
  std::vector<float> continues, weights, targets;
  RecurrentState<float> initial;  // each sequence's initial state; empty: zero
};

struct ValueFitConfig {
  int max_iterations = 20;
  double l2 = 0.0;          // weight decay on φ
  int bptt_truncation = 0;  // truncated backpropagation through time (0: whole episodes)
  // Stop once an L-BFGS iteration lowers the loss by less than this fraction of it (0: run
  // all max_iterations).
  double relative_decrease = 0.0;
  // Fit on windows of this many steps (0: whole sequences) that start from the states of a
  // pass at the φ being fitted (sequence_windows.hpp), and on every subsample-th of them only
  // (0: the value network's kind decides, kAutoSubsample). fit() fits the batch it is given;
  // fit_batch() applies these two.
  int window = 50;
  int subsample = 0;
  void validate() const;
};

using ValueFitStats = FitStats;  // weighted mean squared error

class ValueFunction {
 public:
  explicit ValueFunction(const NetworkSpec& spec);  // spec.output_size must be 1

  const Network<float>& network() const { return net_; }
  std::int64_t parameter_count() const { return net_.parameter_count(); }
  void initialize(std::span<float> phi, std::uint64_t seed) const;

  // V for every sample of the batch, into `values` (steps·batch values). The pass stays in
  // `cache` (fit_batch() takes its states).
  void predict(const float* phi, const Matrix<float>& observations, int steps, int batch, std::span<const float> continues,
               std::span<float> values, NetworkCache<float>& cache) const;
  void predict(const float* phi, const Matrix<float>& observations, int steps, int batch, std::span<const float> continues,
               std::span<float> values) const;

  // Weighted mean squared error and its gradient (overwritten).
  double loss_gradient(const float* phi, const ValueBatch& batch, NetworkCache<float>& cache, float* gradient,
                       int truncation_steps = 0) const;

  // Runs L-BFGS on φ in place; keeps the best φ it evaluated. A line-search failure ends
  // the fit early rather than failing the update. With a reducer, `batch` is this worker's
  // part and every worker fits the same φ on the loss over all parts.
  ValueFitStats fit(std::span<float> phi, const ValueBatch& batch, const ValueFitConfig& config,
                    Reducer* reducer = nullptr) const;

 private:
  Network<float> net_;
};

// The subsample `subsample` 0 stands for: every 4th window for an LSTM value network (its
// update on a hover batch 0.72 s instead of 1.12 s, docs/benchmarks.md), every window for an
// MLP one (cheap to fit; on every 4th, one hover seed of 3 never learned in 600 k env steps).
int value_subsample_for(Trunk value_network, int subsample);

// The batch a fit runs on: `full` (whole sequences) cut into config.window-step windows that
// start from the states of `pass_at_phi` (predict()'s pass over `full` at the φ to be fitted),
// every config.subsample-th window (≥ 1: resolved) from `offset` on (0 ≤ offset < subsample; a caller varies
// it between updates so every sample is fitted in turn). Into `out` (buffers reused).
void fit_batch(const ValueBatch& full, const NetworkCache<float>& pass_at_phi, const ValueFitConfig& config, int offset,
               ValueBatch& out);

// What fit() hands L-BFGS: the loss at x (φ in double) and its gradient, reduced over the
// workers, plus the L2 term; it keeps the best point it evaluated. Its buffers are sized at
// construction (the network cache on the first evaluation), so evaluations allocate nothing.
class ValueFitObjective {
 public:
  ValueFitObjective(const ValueFunction& value, const ValueBatch& batch, const ValueFitConfig& config, Reducer* reducer);

  double operator()(const Eigen::VectorXd& x, Eigen::VectorXd& grad);

  const BestPoint& best() const { return best_; }

 private:
  const ValueFunction& value_;
  const ValueBatch& batch_;
  const ValueFitConfig& config_;
  Reducer* reducer_;
  double weight_ = 0.0;
  NetworkCache<float> cache_;
  Vector<float> phi32_, grad32_;
  Eigen::VectorXd loss_and_gradient_;
  BestPoint best_;
};

}  // namespace quadcrl::policy
