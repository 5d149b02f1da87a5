#include "policy/networks/value_function.hpp"

#include <limits>
#include <stdexcept>

#include <LBFGS.h>

namespace quadcrl::policy {

void ValueFitConfig::validate() const {
  if (max_iterations < 1 || max_iterations > 10000) throw std::invalid_argument("value fit: max_iterations must be in [1, 10000]");
  if (!(l2 >= 0 && std::isfinite(l2))) throw std::invalid_argument("value fit: l2 must be >= 0");
  if (bptt_truncation < 0) throw std::invalid_argument("value fit: bptt_truncation must be >= 0");
}

ValueFunction::ValueFunction(const NetworkSpec& spec) : net_(spec) {
  if (spec.output_size != 1) throw std::invalid_argument("ValueFunction: the network must have one output");
}

void ValueFunction::initialize(std::span<float> phi, std::uint64_t seed) const { net_.initialize(phi, seed, 1.0f); }

void ValueFunction::predict(const float* phi, const Matrix<float>& observations, int steps, int batch,
                            std::span<const float> continues, std::span<float> values) const {
  NetworkCache<float> cache;
  net_.forward(phi, observations, steps, batch, continues, nullptr, cache);
  Eigen::Map<Matrix<float>>(values.data(), 1, cache.output.cols()) = cache.output;
}

double ValueFunction::loss_gradient(const float* phi, const ValueBatch& b, NetworkCache<float>& cache, float* gradient,
                                    int truncation_steps) const {
  net_.forward(phi, b.observations, b.steps, b.batch, b.continues, nullptr, cache);
  const Eigen::Index n = cache.output.cols();
  const Eigen::Map<const Eigen::RowVectorXf> w(b.weights.data(), n), target(b.targets.data(), n);
  const double total = w.sum();
  const Eigen::RowVectorXf error = cache.output.row(0) - target;
  const Matrix<float> d_output = (2.0f / static_cast<float>(total)) * error.cwiseProduct(w);
  std::fill(gradient, gradient + net_.parameter_count(), 0.0f);
  net_.backward(phi, cache, d_output, gradient, truncation_steps);
  return static_cast<double>(error.cwiseProduct(error).cwiseProduct(w).sum()) / total;
}

ValueFitStats ValueFunction::fit(std::span<float> phi, const ValueBatch& batch, const ValueFitConfig& config,
                                 Reducer* reducer) const {
  config.validate();
  const Eigen::Index n = net_.parameter_count();
  NetworkCache<float> cache;
  Vector<float> phi32(n), grad32(n);
  Eigen::VectorXd loss_and_gradient(n + 1);
  double weight = 0;
  for (float w : batch.weights) weight += w;
  ValueFitStats stats;
  double best = std::numeric_limits<double>::infinity();
  Eigen::VectorXd best_x;
  auto objective = [&](const Eigen::VectorXd& x, Eigen::VectorXd& grad) {
    phi32 = x.cast<float>();
    loss_and_gradient[n] = loss_gradient(phi32.data(), batch, cache, grad32.data(), config.bptt_truncation);
    loss_and_gradient.head(n) = grad32.cast<double>();
    weighted_mean(reducer, loss_and_gradient, weight);
    double loss = loss_and_gradient[n];
    grad = loss_and_gradient.head(n);
    if (config.l2 > 0) {
      loss += config.l2 * x.squaredNorm();
      grad += 2.0 * config.l2 * x;
    }
    if (stats.evaluations++ == 0) stats.loss_before = loss;
    if (std::isfinite(loss) && loss < best) {
      best = loss;
      best_x = x;
    }
    return std::isfinite(loss) ? loss : std::numeric_limits<double>::max();
  };
  LBFGSpp::LBFGSParam<double> param;
  param.max_iterations = config.max_iterations;
  param.epsilon = 1e-8;
  param.max_linesearch = 20;
  LBFGSpp::LBFGSSolver<double> solver(param);
  Eigen::VectorXd x = Eigen::Map<const Vector<float>>(phi.data(), n).cast<double>();
  double fx = 0;
  try {
    solver.minimize(objective, x, fx);
  } catch (const std::exception&) {
    // LBFGSpp throws when its line search cannot make progress; the best point stands.
  }
  if (best_x.size() == n) Eigen::Map<Vector<float>>(phi.data(), n) = best_x.cast<float>();
  stats.loss_after = best;
  return stats;
}

}  // namespace quadcrl::policy
