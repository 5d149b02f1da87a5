#include "policy/behaviour_cloning.hpp"

#include <stdexcept>
#include <string>

#include <LBFGS.h>

namespace quadcrl::policy {

namespace {

void check_batch(const GaussianPolicy<float>& policy, const DemonstrationBatch& b) {
  const auto n = static_cast<Eigen::Index>(b.steps) * b.batch;
  if (b.observations.rows() != policy.spec().observation_size || b.actions.rows() != policy.spec().action_size ||
      b.observations.cols() != n || b.actions.cols() != n || b.continues.size() != static_cast<std::size_t>(n) ||
      b.weights.size() != static_cast<std::size_t>(n))
    throw std::invalid_argument("behaviour cloning: the demonstration batch does not fit the policy's sizes");
}

// What L-BFGS minimises: the loss at x (θ in double) and its gradient; keeps the best point.
class CloningObjective {
 public:
  CloningObjective(const GaussianPolicy<float>& policy, const DemonstrationBatch& batch, const CloningConfig& config)
      : policy_(policy),
        batch_(batch),
        config_(config),
        theta32_(policy.parameter_count()),
        grad32_(policy.parameter_count()),
        best_(policy.parameter_count()) {}

  double operator()(const Eigen::VectorXd& x, Eigen::VectorXd& grad) {
    theta32_ = x.cast<float>();
    grad32_.setZero();
    policy_.evaluate(theta32_.data(), batch_.observations, batch_.steps, batch_.batch, batch_.continues, nullptr, cache_);
    const double loss = policy_.mean_error_gradient(theta32_.data(), cache_, batch_.actions, batch_.weights, grad32_.data(),
                                                    config_.bptt_truncation);
    grad = grad32_.cast<double>();
    best_.record(loss, x);
    return loss;
  }

  const BestPoint& best() const { return best_; }

 private:
  const GaussianPolicy<float>& policy_;
  const DemonstrationBatch& batch_;
  const CloningConfig& config_;
  PolicyCache<float> cache_;
  Vector<float> theta32_, grad32_;
  BestPoint best_;
};

}  // namespace

void CloningConfig::validate() const {
  if (max_iterations < 1 || max_iterations > 100000) throw std::invalid_argument("cloning max_iterations must be in [1, 10^5]");
  if (bptt_truncation < 0) throw std::invalid_argument("cloning bptt_truncation must be >= 0");
}

double mean_action_error(const GaussianPolicy<float>& policy, const float* theta, const DemonstrationBatch& batch) {
  check_batch(policy, batch);
  PolicyCache<float> cache;
  policy.evaluate(theta, batch.observations, batch.steps, batch.batch, batch.continues, nullptr, cache);
  std::vector<float> unused(policy.parameter_count());
  return policy.mean_error_gradient(theta, cache, batch.actions, batch.weights, unused.data());
}

CloningStats clone_mean_action(const GaussianPolicy<float>& policy, std::span<float> theta, const DemonstrationBatch& batch,
                               const CloningConfig& config) {
  config.validate();
  check_batch(policy, batch);
  const Eigen::Index n = policy.parameter_count();
  if (static_cast<Eigen::Index>(theta.size()) != n) throw std::invalid_argument("behaviour cloning: θ has the wrong size");
  CloningObjective objective(policy, batch, config);
  LBFGSpp::LBFGSParam<double> param;
  param.max_iterations = config.max_iterations;
  param.epsilon = 1e-8;
  param.max_linesearch = 20;
  return minimize_keeping_best(objective, theta, param);
}

}  // namespace quadcrl::policy
