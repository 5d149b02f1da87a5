#include "policy/networks/value_function.hpp"

#include <limits>
#include <stdexcept>

#include "policy/networks/sequence_windows.hpp"

#include <LBFGS.h>

namespace quadcrl::policy {

void ValueFitConfig::validate() const {
  if (max_iterations < 1 || max_iterations > 10000)
    throw std::invalid_argument("value fit: max_iterations must be in [1, 10000]");
  if (!(l2 >= 0 && std::isfinite(l2))) throw std::invalid_argument("value fit: l2 must be >= 0");
  if (bptt_truncation < 0) throw std::invalid_argument("value fit: bptt_truncation must be >= 0");
  if (!(relative_decrease >= 0 && relative_decrease < 1))
    throw std::invalid_argument("value fit: relative_decrease must be in [0, 1)");
  if (window < 0) throw std::invalid_argument("value fit: window must be >= 0");
  if (subsample < 0) throw std::invalid_argument("value fit: subsample must be >= 0");
}

ValueFunction::ValueFunction(const NetworkSpec& spec) : net_(spec) {
  if (spec.output_size != 1) throw std::invalid_argument("ValueFunction: the network must have one output");
}

void ValueFunction::initialize(std::span<float> phi, std::uint64_t seed) const { net_.initialize(phi, seed, 1.0f); }

void ValueFunction::predict(const float* phi, const Matrix<float>& observations, int steps, int batch,
                            std::span<const float> continues, std::span<float> values, NetworkCache<float>& cache) const {
  net_.forward(phi, observations, steps, batch, continues, nullptr, cache);
  Eigen::Map<Matrix<float>>(values.data(), 1, cache.output.cols()) = cache.output;
}

void ValueFunction::predict(const float* phi, const Matrix<float>& observations, int steps, int batch,
                            std::span<const float> continues, std::span<float> values) const {
  NetworkCache<float> cache;
  predict(phi, observations, steps, batch, continues, values, cache);
}

int value_subsample_for(Trunk value_network, int subsample) {
  if (subsample > 0) return subsample;
  return value_network == Trunk::kLstm ? 4 : 1;
}

void fit_batch(const ValueBatch& full, const NetworkCache<float>& pass_at_phi, const ValueFitConfig& config, int offset,
               ValueBatch& out) {
  const SequenceWindows windows(full.steps, full.batch, config.window > 0 ? config.window : full.steps, config.subsample, offset);
  out.steps = windows.steps();
  out.batch = windows.batch();
  windows.gather(full.observations, out.observations);
  windows.gather<float>(full.continues, out.continues, 0.0f);
  windows.gather<float>(full.weights, out.weights, 0.0f);
  windows.gather<float>(full.targets, out.targets, 0.0f);
  windows.initial_states(pass_at_phi, out.initial);
}

double ValueFunction::loss_gradient(const float* phi, const ValueBatch& b, NetworkCache<float>& cache, float* gradient,
                                    int truncation_steps) const {
  net_.forward(phi, b.observations, b.steps, b.batch, b.continues, b.initial.h.size() > 0 ? &b.initial : nullptr, cache);
  const Eigen::Index n = cache.output.cols();
  const Eigen::Map<const Eigen::RowVectorXf> w(b.weights.data(), n), target(b.targets.data(), n);
  const double total = w.sum();
  // The error, then ∂L/∂output in place, in the cache's scratch (a row vector, as it is
  // summed): no temporaries.
  cache.d_output.resize(1, n);
  Eigen::Map<Eigen::RowVectorXf> error(cache.d_output.data(), n);
  error = cache.output.row(0) - target;
  const double loss = static_cast<double>(error.cwiseProduct(error).cwiseProduct(w).sum()) / total;
  error = (2.0f / static_cast<float>(total)) * error.cwiseProduct(w);
  std::fill(gradient, gradient + net_.parameter_count(), 0.0f);
  net_.backward(phi, cache, cache.d_output, gradient, truncation_steps);
  return loss;
}

ValueFitObjective::ValueFitObjective(const ValueFunction& value, const ValueBatch& batch, const ValueFitConfig& config,
                                     Reducer* reducer)
    : value_(value),
      batch_(batch),
      config_(config),
      reducer_(reducer),
      phi32_(value.parameter_count()),
      grad32_(value.parameter_count()),
      loss_and_gradient_(value.parameter_count() + 1),
      best_(value.parameter_count()) {
  for (float w : batch.weights) weight_ += w;
}

double ValueFitObjective::operator()(const Eigen::VectorXd& x, Eigen::VectorXd& grad) {
  const Eigen::Index n = value_.parameter_count();
  phi32_ = x.cast<float>();
  loss_and_gradient_[n] = value_.loss_gradient(phi32_.data(), batch_, cache_, grad32_.data(), config_.bptt_truncation);
  loss_and_gradient_.head(n) = grad32_.cast<double>();
  weighted_mean(reducer_, loss_and_gradient_, weight_);
  double loss = loss_and_gradient_[n];
  grad = loss_and_gradient_.head(n);
  if (config_.l2 > 0) {
    loss += config_.l2 * x.squaredNorm();
    grad += 2.0 * config_.l2 * x;
  }
  best_.record(loss, x);
  return std::isfinite(loss) ? loss : std::numeric_limits<double>::max();
}

ValueFitStats ValueFunction::fit(std::span<float> phi, const ValueBatch& batch, const ValueFitConfig& config,
                                 Reducer* reducer) const {
  config.validate();
  if (static_cast<Eigen::Index>(phi.size()) != net_.parameter_count())
    throw std::invalid_argument("value fit: φ has the wrong size");
  ValueFitObjective objective(*this, batch, config, reducer);
  LBFGSpp::LBFGSParam<double> param;
  param.max_iterations = config.max_iterations;
  param.epsilon = 1e-8;
  param.max_linesearch = 20;
  if (config.relative_decrease > 0) {
    param.past = 1;
    param.delta = config.relative_decrease;
  }
  return minimize_keeping_best(objective, phi, param);
}

}  // namespace quadcrl::policy
