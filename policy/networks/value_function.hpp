// The value function V_φ: a Network with one linear output, fitted to Monte-Carlo (or λ-)
// returns by L-BFGS (LBFGSpp), a bounded number of iterations per update (thesis §4.5.2).
// φ is a flat float vector owned by the caller. Immutable after construction.
#pragma once

#include <span>
#include <vector>

#include "policy/networks/network.hpp"
#include "policy/trpo/reducer.hpp"

namespace quadcrl::policy {

struct ValueBatch {
  Matrix<float> observations;
  int steps = 0, batch = 0;
  std::vector<float> continues, weights, targets;
};

struct ValueFitConfig {
  int max_iterations = 20;
  double l2 = 0.0;  // weight decay on φ
  int bptt_truncation = 0;  // truncated backpropagation through time (0: whole episodes)
  void validate() const;
};

struct ValueFitStats {
  double loss_before = 0.0, loss_after = 0.0;  // weighted mean squared error
  int evaluations = 0;
};

class ValueFunction {
 public:
  explicit ValueFunction(const NetworkSpec& spec);  // spec.output_size must be 1

  const Network<float>& network() const { return net_; }
  std::int64_t parameter_count() const { return net_.parameter_count(); }
  void initialize(std::span<float> phi, std::uint64_t seed) const;

  // V for every sample of the batch, into `values` (steps·batch values).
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

}  // namespace quadcrl::policy
