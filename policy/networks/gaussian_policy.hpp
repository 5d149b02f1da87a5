// The stochastic policy: a diagonal Gaussian over actions whose mean (and, for the thesis's
// network, standard deviation) come from a Network. Two σ heads:
//   kSoftplus          σ = softplus(z) + floor, z a second linear head of the trunk (LSTM policy);
//   kStateIndependent  σ = exp(s), s a free vector at the end of θ (the MLP option).
// Actions live in normalised units: the caller maps [-1, 1] onto the task's bounds.
//
// θ layout: the network's parameters, then (kStateIndependent) the action_size log-σ values.
// Immutable after construction; PolicyCache is per caller.
#pragma once

#include <cstdint>
#include <span>
#include <vector>

#include "policy/networks/network.hpp"

namespace quadcrl::policy {

enum class SigmaHead { kSoftplus, kStateIndependent };

struct PolicySpec {
  Trunk trunk = Trunk::kLstm;
  int observation_size = 0;
  int action_size = 0;
  int hidden_size = 128;
  int trunk_size = 128;
  SigmaHead sigma_head = SigmaHead::kSoftplus;
  double initial_sigma = 0.5;  // normalised action units
  double sigma_floor = 1e-3;

  NetworkSpec network() const;
  void validate() const;
  bool operator==(const PolicySpec&) const = default;
};

// The thesis's policy (dense 128 tanh → LSTM 128, softplus σ) or the MLP option (64-64 tanh,
// state-independent log σ).
PolicySpec thesis_policy(int observation_size, int action_size);
PolicySpec mlp_policy(int observation_size, int action_size);

// Per caller. Its buffers are sized by the first call and reused, so calls on batches of
// one shape allocate nothing.
template <class S>
struct PolicyCache {
  NetworkCache<S> net;
  Matrix<S> mean, sigma;  // action_size × N
  Matrix<S> sigma_slope;  // dσ/d(head output): sigmoid(z) or σ
  // Scratch: the head's output derivative, the Jacobian-vector product, the derivatives
  // by μ and σ, a value and a coefficient per sample, the state-independent σ.
  Matrix<S> d_output, jv, d_mean, d_sigma;
  std::vector<S> sample_values;
  Eigen::Array<S, 1, Eigen::Dynamic> sample_coefficients;
  Vector<S> sigma_column;
};

template <class S>
class GaussianPolicy {
 public:
  explicit GaussianPolicy(const PolicySpec& spec);

  const PolicySpec& spec() const { return spec_; }
  const Network<S>& network() const { return net_; }
  std::int64_t parameter_count() const;
  void initialize(std::span<S> theta, std::uint64_t seed) const;

  // Mean and σ of every sample; the result is cache.mean, cache.sigma.
  void evaluate(const S* theta, const Matrix<S>& observations, int steps, int batch, std::span<const S> continues,
                const RecurrentState<S>* initial, PolicyCache<S>& cache) const;

  // Surrogate L(θ) = Σ w·A·exp(log π(a) − log π_old(a)) / Σ w at the cached point, and its
  // gradient added to `gradient` (back through time, truncated every `truncation_steps`
  // steps when > 0).
  double surrogate_gradient(const S* theta, PolicyCache<S>& cache, const Matrix<S>& actions, std::span<const S> advantages,
                            std::span<const S> weights, std::span<const S> old_log_prob, S* gradient,
                            int truncation_steps = 0) const;

  // Mean KL(old ‖ π_θ) = Σ w·KL / Σ w against a fixed old distribution, with its gradient.
  double kl_gradient(const S* theta, PolicyCache<S>& cache, const Matrix<S>& old_mean, const Matrix<S>& old_sigma,
                     std::span<const S> weights, S* gradient) const;

  // Behaviour cloning's loss at the cached point: the weighted mean squared error of the mean
  // action against demonstrated actions, Σ w·‖μ − a‖² / Σ w, with its gradient added to
  // `gradient` (σ's parameters get none).
  double mean_error_gradient(const S* theta, PolicyCache<S>& cache, const Matrix<S>& actions, std::span<const S> weights,
                             S* gradient, int truncation_steps = 0) const;

  // F v, F = Σ w Jᵀ M J / Σ w the Fisher matrix of the Gaussian in (μ, σ) (M = diag(1/σ², 2/σ²))
  // pulled back through the network's Jacobian J at the cached point: a forward-mode pass
  // then a reverse-mode pass, no finite differences. Overwrites `out`.
  void fisher_vector_product(const S* theta, PolicyCache<S>& cache, std::span<const S> weights, const S* v, S* out) const;

 private:
  void backward_through_heads(const S* theta, PolicyCache<S>& cache, const Matrix<S>& d_mean, const Matrix<S>& d_sigma,
                              S* gradient, int truncation_steps = 0) const;

  PolicySpec spec_;
  Network<S> net_;
};

// Per-sample log density, KL(p0 ‖ p1) and entropy of diagonal Gaussians (sums over action
// dimensions), written into `out` (N values).
template <class S>
void gaussian_log_prob(const Matrix<S>& mean, const Matrix<S>& sigma, const Matrix<S>& actions, std::span<S> out);
template <class S>
void gaussian_kl(const Matrix<S>& mean0, const Matrix<S>& sigma0, const Matrix<S>& mean1, const Matrix<S>& sigma1,
                 std::span<S> out);
template <class S>
double gaussian_mean_entropy(const Matrix<S>& sigma, std::span<const S> weights);

extern template class GaussianPolicy<float>;
extern template class GaussianPolicy<double>;

}  // namespace quadcrl::policy
