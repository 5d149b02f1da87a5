#include "policy/trpo/trpo.hpp"

#include <chrono>
#include <cmath>
#include <optional>
#include <stdexcept>

#include "policy/trpo/conjugate_gradient.hpp"

namespace quadcrl::policy {

namespace {

using Clock = std::chrono::steady_clock;

double seconds_since(Clock::time_point start) { return std::chrono::duration<double>(Clock::now() - start).count(); }

struct SurrogateAndKl {
  double surrogate = 0.0, kl = 0.0;
};

// Forward pass at `theta` against the old distribution.
SurrogateAndKl evaluate_step(const GaussianPolicy<float>& policy, const float* theta, const PolicyBatch& b,
                             const PolicyCache<float>& old, std::span<const float> old_log_prob, PolicyCache<float>& c,
                             Reducer* reducer) {
  policy.evaluate(theta, b.observations, b.steps, b.batch, b.continues, nullptr, c);
  const auto n = static_cast<std::size_t>(b.observations.cols());
  std::vector<float> log_prob(n), kl(n);
  gaussian_log_prob<float>(c.mean, c.sigma, b.actions, log_prob);
  gaussian_kl<float>(old.mean, old.sigma, c.mean, c.sigma, kl);
  double w = 0, surrogate = 0, mean_kl = 0;
  for (std::size_t k = 0; k < n; ++k) {
    w += b.weights[k];
    surrogate += b.weights[k] * b.advantages[k] * std::exp(static_cast<double>(log_prob[k]) - old_log_prob[k]);
    mean_kl += b.weights[k] * kl[k];
  }
  double means[2] = {surrogate / w, mean_kl / w};
  weighted_mean(reducer, means, w);
  return {means[0], means[1]};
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
  if (line_search_steps < 1 || line_search_steps > 100) throw std::invalid_argument("trpo: line_search_steps must be in [1, 100]");
  if (!(backtrack_ratio > 0 && backtrack_ratio < 1)) throw std::invalid_argument("trpo: backtrack_ratio must be in (0, 1)");
  if (fisher_subsample < 1) throw std::invalid_argument("trpo: fisher_subsample must be >= 1");
  if (bptt_truncation < 0) throw std::invalid_argument("trpo: bptt_truncation must be >= 0");
}

PolicyBatch every_kth_sequence(const PolicyBatch& b, int k) {
  if (k <= 1) return b;
  std::vector<int> columns;
  for (int s = 0; s < b.batch; s += k) columns.push_back(s);
  PolicyBatch out;
  out.steps = b.steps;
  out.batch = static_cast<int>(columns.size());
  const Eigen::Index n = static_cast<Eigen::Index>(out.steps) * out.batch;
  out.observations.resize(b.observations.rows(), n);
  out.actions.resize(b.actions.rows(), n);
  for (int t = 0; t < b.steps; ++t)
    for (int j = 0; j < out.batch; ++j) {
      const Eigen::Index from = static_cast<Eigen::Index>(t) * b.batch + columns[j];
      out.observations.col(t * out.batch + j) = b.observations.col(from);
      out.actions.col(t * out.batch + j) = b.actions.col(from);
      out.continues.push_back(b.continues[from]);
      out.weights.push_back(b.weights[from]);
      out.advantages.push_back(b.advantages[from]);
    }
  return out;
}

TrpoStats trpo_update(const GaussianPolicy<float>& policy, std::span<float> theta, const PolicyBatch& b,
                      const TrpoConfig& config, Reducer* reducer) {
  config.validate();
  TrpoStats stats;
  const std::int64_t n_params = policy.parameter_count();
  auto start = Clock::now();

  PolicyCache<float> old;
  policy.evaluate(theta.data(), b.observations, b.steps, b.batch, b.continues, nullptr, old);
  std::vector<float> old_log_prob(b.observations.cols());
  gaussian_log_prob<float>(old.mean, old.sigma, b.actions, old_log_prob);
  const double weight = total_weight(b.weights);
  stats.entropy = gaussian_mean_entropy<float>(old.sigma, b.weights);
  weighted_mean(reducer, {&stats.entropy, 1}, weight);
  Vector<float> g = Vector<float>::Zero(n_params);
  policy.surrogate_gradient(theta.data(), old, b.actions, b.advantages, b.weights, old_log_prob, g.data(),
                            config.bptt_truncation);
  Eigen::VectorXd gradient = g.cast<double>();
  weighted_mean(reducer, gradient, weight);
  stats.gradient_s = seconds_since(start);
  if (!gradient.allFinite()) throw std::runtime_error("trpo: the policy gradient is not finite");
  if (gradient.squaredNorm() == 0.0) return stats;

  start = Clock::now();
  std::optional<PolicyBatch> subsample;
  if (config.fisher_subsample > 1) subsample = every_kth_sequence(b, config.fisher_subsample);
  const PolicyBatch& fisher_batch = subsample ? *subsample : b;
  PolicyCache<float> fisher_cache;
  policy.evaluate(theta.data(), fisher_batch.observations, fisher_batch.steps, fisher_batch.batch, fisher_batch.continues,
                  nullptr, fisher_cache);
  const double fisher_weight = total_weight(fisher_batch.weights);
  Vector<float> v32(n_params), fv32(n_params);
  auto damped_fisher = [&](const Eigen::VectorXd& v, Eigen::VectorXd& out) {
    v32 = v.cast<float>();
    policy.fisher_vector_product(theta.data(), fisher_cache, fisher_batch.weights, v32.data(), fv32.data());
    out = fv32.cast<double>();
    weighted_mean(reducer, out, fisher_weight);
    out += config.cg_damping * v;
    ++stats.fisher_products;
  };
  const CgResult cg = conjugate_gradient(damped_fisher, gradient, config.cg_iterations);
  stats.cg_iterations = cg.iterations;
  Eigen::VectorXd fx(n_params);
  damped_fisher(cg.x, fx);
  stats.fisher_s = seconds_since(start);
  const double shs = 0.5 * cg.x.dot(fx);
  if (!(shs > 0.0) || !std::isfinite(shs)) return stats;
  const Eigen::VectorXd full_step = cg.x * std::sqrt(config.max_kl / shs);

  start = Clock::now();
  const Vector<float> theta_old = Eigen::Map<const Vector<float>>(theta.data(), n_params);
  PolicyCache<float> trial;
  const double surrogate_old = evaluate_step(policy, theta_old.data(), b, old, old_log_prob, trial, reducer).surrogate;
  double fraction = 1.0;
  Vector<float> candidate(n_params);
  for (int k = 0; k < config.line_search_steps; ++k, fraction *= config.backtrack_ratio) {
    candidate = theta_old + (fraction * full_step).cast<float>();
    const SurrogateAndKl r = evaluate_step(policy, candidate.data(), b, old, old_log_prob, trial, reducer);
    if (std::isfinite(r.surrogate) && r.kl <= config.max_kl && r.surrogate > surrogate_old) {
      Eigen::Map<Vector<float>>(theta.data(), n_params) = candidate;
      stats.accepted = true;
      stats.step_fraction = fraction;
      stats.kl = r.kl;
      stats.surrogate_gain = r.surrogate - surrogate_old;
      stats.expected_gain = fraction * gradient.dot(full_step);
      break;
    }
  }
  stats.line_search_s = seconds_since(start);
  return stats;
}

}  // namespace quadcrl::policy
