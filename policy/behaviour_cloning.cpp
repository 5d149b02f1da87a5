#include "policy/behaviour_cloning.hpp"

#include <cmath>
#include <limits>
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
      : policy_(policy), batch_(batch), config_(config), theta32_(policy.parameter_count()),
        grad32_(policy.parameter_count()) {}

  double operator()(const Eigen::VectorXd& x, Eigen::VectorXd& grad) {
    theta32_ = x.cast<float>();
    grad32_.setZero();
    policy_.evaluate(theta32_.data(), batch_.observations, batch_.steps, batch_.batch, batch_.continues, nullptr, cache_);
    const double loss = policy_.mean_error_gradient(theta32_.data(), cache_, batch_.actions, batch_.weights, grad32_.data(),
                                                    config_.bptt_truncation);
    grad = grad32_.cast<double>();
    if (evaluations_++ == 0) first_loss_ = loss;
    if (std::isfinite(loss) && loss < best_loss_) {
      best_loss_ = loss;
      best_x_ = x;
    }
    return loss;
  }

  int evaluations() const { return evaluations_; }
  double first_loss() const { return first_loss_; }
  double best_loss() const { return best_loss_; }
  const Eigen::VectorXd& best_x() const { return best_x_; }

 private:
  const GaussianPolicy<float>& policy_;
  const DemonstrationBatch& batch_;
  const CloningConfig& config_;
  PolicyCache<float> cache_;
  Vector<float> theta32_, grad32_;
  Eigen::VectorXd best_x_;
  int evaluations_ = 0;
  double first_loss_ = 0.0, best_loss_ = std::numeric_limits<double>::infinity();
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
  LBFGSpp::LBFGSSolver<double> solver(param);
  Eigen::VectorXd x = Eigen::Map<const Vector<float>>(theta.data(), n).cast<double>();
  double fx = 0;
  try {
    solver.minimize(objective, x, fx);
  } catch (const std::exception&) {
    // LBFGSpp throws when its line search cannot make progress; the best point stands.
  }
  if (std::isfinite(objective.best_loss())) Eigen::Map<Vector<float>>(theta.data(), n) = objective.best_x().cast<float>();
  return {objective.first_loss(), objective.best_loss(), objective.evaluations()};
}

}  // namespace quadcrl::policy
