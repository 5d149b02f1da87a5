#include "policy/trpo/trpo.hpp"

#include <chrono>
#include <cmath>
#include <stdexcept>

#include "core/clock.hpp"

namespace quadcrl::policy {

namespace {

struct SurrogateAndKl {
  double surrogate = 0.0, kl = 0.0;
};

// Forward pass at `theta` (into ws.trial) against the old distribution.
SurrogateAndKl evaluate_step(const GaussianPolicy<float>& policy, const float* theta, const PolicyBatch& b, TrpoWorkspace& ws,
                             Reducer* reducer) {
  PolicyCache<float>& c = ws.trial;
  policy.evaluate(theta, b.observations, b.steps, b.batch, b.continues, nullptr, c);
  const auto n = static_cast<std::size_t>(b.observations.cols());
  ws.log_prob.resize(n);
  ws.kl.resize(n);
  gaussian_log_prob<float>(c.mean, c.sigma, b.actions, ws.log_prob);
  gaussian_kl<float>(ws.old.mean, ws.old.sigma, c.mean, c.sigma, ws.kl);
  double w = 0, surrogate = 0, mean_kl = 0;
  for (std::size_t k = 0; k < n; ++k) {
    w += b.weights[k];
    surrogate += b.weights[k] * b.advantages[k] * std::exp(static_cast<double>(ws.log_prob[k]) - ws.old_log_prob[k]);
    mean_kl += b.weights[k] * ws.kl[k];
  }
  double means[2] = {surrogate / w, mean_kl / w};
  weighted_mean(reducer, means, w);
  return {means[0], means[1]};
}

double mean_advantage(const PolicyBatch& b) {
  double sum = 0, w = 0;
  for (std::size_t k = 0; k < b.weights.size(); ++k) {
    sum += b.weights[k] * b.advantages[k];
    w += b.weights[k];
  }
  return sum / w;
}

double total_weight(std::span<const float> weights) {
  double w = 0;
  for (float x : weights) w += x;
  return w;
}

}  // namespace

void TrpoConfig::validate() const {
  if (!(max_kl > 0 && max_kl < 1)) throw std::invalid_argument("trpo: max_kl must be in (0, 1)");
  if (cg_iterations < 1 || cg_iterations > 1000) throw std::invalid_argument("trpo: cg_iterations must be in [1, 1000]");
  if (!(cg_damping >= 0 && std::isfinite(cg_damping))) throw std::invalid_argument("trpo: cg_damping must be >= 0");
  if (line_search_steps < 1 || line_search_steps > 100)
    throw std::invalid_argument("trpo: line_search_steps must be in [1, 100]");
  if (!(backtrack_ratio > 0 && backtrack_ratio < 1)) throw std::invalid_argument("trpo: backtrack_ratio must be in (0, 1)");
  if (fisher_subsample < 1) throw std::invalid_argument("trpo: fisher_subsample must be >= 1");
  if (bptt_truncation < 0) throw std::invalid_argument("trpo: bptt_truncation must be >= 0");
}

void every_kth_sequence(const PolicyBatch& b, int k, PolicyBatch& out) {
  if (k <= 1) {
    out = b;
    return;
  }
  out.steps = b.steps;
  out.batch = (b.batch + k - 1) / k;  // sequences 0, k, 2k, …
  const Eigen::Index n = static_cast<Eigen::Index>(out.steps) * out.batch;
  out.observations.resize(b.observations.rows(), n);
  out.actions.resize(b.actions.rows(), n);
  out.continues.resize(n);
  out.weights.resize(n);
  out.advantages.resize(n);
  for (int t = 0; t < b.steps; ++t)
    for (int j = 0; j < out.batch; ++j) {
      const Eigen::Index from = static_cast<Eigen::Index>(t) * b.batch + static_cast<Eigen::Index>(j) * k;
      const Eigen::Index to = static_cast<Eigen::Index>(t) * out.batch + j;
      out.observations.col(to) = b.observations.col(from);
      out.actions.col(to) = b.actions.col(from);
      out.continues[to] = b.continues[from];
      out.weights[to] = b.weights[from];
      out.advantages[to] = b.advantages[from];
    }
}

PolicyBatch every_kth_sequence(const PolicyBatch& b, int k) {
  PolicyBatch out;
  every_kth_sequence(b, k, out);
  return out;
}

TrpoStats trpo_update(const GaussianPolicy<float>& policy, std::span<float> theta, const PolicyBatch& b, const TrpoConfig& config,
                      Reducer* reducer) {
  TrpoWorkspace workspace;
  return trpo_update(policy, theta, b, config, reducer, workspace);
}

TrpoStats trpo_update(const GaussianPolicy<float>& policy, std::span<float> theta, const PolicyBatch& b, const TrpoConfig& config,
                      Reducer* reducer, TrpoWorkspace& ws) {
  config.validate();
  TrpoStats stats;
  const std::int64_t n_params = policy.parameter_count();
  auto start = SteadyClock::now();

  policy.evaluate(theta.data(), b.observations, b.steps, b.batch, b.continues, nullptr, ws.old);
  ws.old_log_prob.resize(b.observations.cols());
  gaussian_log_prob<float>(ws.old.mean, ws.old.sigma, b.actions, ws.old_log_prob);
  const double weight = total_weight(b.weights);
  stats.entropy = gaussian_mean_entropy<float>(ws.old.sigma, b.weights);
  weighted_mean(reducer, {&stats.entropy, 1}, weight);
  ws.g.setZero(n_params);
  policy.surrogate_gradient(theta.data(), ws.old, b.actions, b.advantages, b.weights, ws.old_log_prob, ws.g.data(),
                            config.bptt_truncation);
  Eigen::VectorXd& gradient = ws.gradient;
  gradient = ws.g.cast<double>();
  weighted_mean(reducer, gradient, weight);
  stats.gradient_s = seconds_since(start);
  if (!gradient.allFinite()) throw std::runtime_error("trpo: the policy gradient is not finite");
  if (gradient.squaredNorm() == 0.0) return stats;

  start = SteadyClock::now();
  const bool subsampled = config.fisher_subsample > 1;
  if (subsampled) every_kth_sequence(b, config.fisher_subsample, ws.subsample);
  const PolicyBatch& fisher_batch = subsampled ? ws.subsample : b;
  policy.evaluate(theta.data(), fisher_batch.observations, fisher_batch.steps, fisher_batch.batch, fisher_batch.continues,
                  nullptr, ws.fisher);
  const double fisher_weight = total_weight(fisher_batch.weights);
  ws.v32.resize(n_params);
  ws.fv32.resize(n_params);
  auto damped_fisher = [&](const Eigen::VectorXd& v, Eigen::VectorXd& out) {
    ws.v32 = v.cast<float>();
    policy.fisher_vector_product(theta.data(), ws.fisher, fisher_batch.weights, ws.v32.data(), ws.fv32.data());
    out = ws.fv32.cast<double>();
    weighted_mean(reducer, out, fisher_weight);
    out += config.cg_damping * v;
    ++stats.fisher_products;
  };
  conjugate_gradient(damped_fisher, gradient, config.cg_iterations, ws.cg);
  const Eigen::VectorXd& x = ws.cg.x;
  stats.cg_iterations = ws.cg.iterations;
  stats.fisher_s = seconds_since(start);
  // xᵀ(F + λI)x without another product: CG's residual is r = g − (F + λI)x.
  const double shs = 0.5 * x.dot(gradient - ws.cg.r);
  if (!(shs > 0.0) || !std::isfinite(shs)) return stats;
  ws.full_step = x * std::sqrt(config.max_kl / shs);

  start = SteadyClock::now();
  ws.theta_old = Eigen::Map<const Vector<float>>(theta.data(), n_params);
  // At θ_old every probability ratio is 1: the surrogate is the mean advantage.
  double surrogate_old = mean_advantage(b);
  weighted_mean(reducer, {&surrogate_old, 1}, weight);
  double fraction = 1.0;
  for (int k = 0; k < config.line_search_steps; ++k, fraction *= config.backtrack_ratio) {
    ws.candidate = ws.theta_old + (fraction * ws.full_step).cast<float>();
    const SurrogateAndKl r = evaluate_step(policy, ws.candidate.data(), b, ws, reducer);
    if (std::isfinite(r.surrogate) && r.kl <= config.max_kl && r.surrogate > surrogate_old) {
      Eigen::Map<Vector<float>>(theta.data(), n_params) = ws.candidate;
      stats.accepted = true;
      stats.step_fraction = fraction;
      stats.kl = r.kl;
      stats.surrogate_gain = r.surrogate - surrogate_old;
      stats.expected_gain = fraction * gradient.dot(ws.full_step);
      break;
    }
  }
  stats.line_search_s = seconds_since(start);
  return stats;
}

}  // namespace quadcrl::policy
