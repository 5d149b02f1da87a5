// Data-parallel reduction for one update computed by several workers (sync mode). Every
// quantity the update needs is a weighted mean over the batch — the gradient, each
// Fisher-vector product, the surrogate and KL of a line-search trial, the value loss and its
// gradient, the advantage moments — so a worker computes it over its own part, and
// weighted_mean() turns that into the mean over every worker's part. Serial code passes a
// null Reducer and nothing is exchanged.
#pragma once

#include <span>
#include <vector>

#include <Eigen/Core>

namespace quadcrl::policy {

class Reducer {
 public:
  virtual ~Reducer() = default;
  // Replaces `values` by their element-wise sum over all workers. Every worker must call it
  // with the same size at the same point, and receives bit-identical sums, so the workers'
  // control flow (CG, line search, L-BFGS) stays in lockstep.
  virtual void sum(std::span<double> values) = 0;

  // Replaces each worker's mean `values` over `weight` samples by the mean over all workers'
  // samples; returns the total weight.
  double mean(std::span<double> values, double weight);

 private:
  std::vector<double> scratch_;
};

// reducer->mean(values, weight), or `weight` unchanged when there is no reducer.
double weighted_mean(Reducer* reducer, std::span<double> values, double weight);
inline double weighted_mean(Reducer* reducer, Eigen::VectorXd& values, double weight) {
  return weighted_mean(reducer, {values.data(), static_cast<std::size_t>(values.size())}, weight);
}

}  // namespace quadcrl::policy
