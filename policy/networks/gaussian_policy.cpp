#include "policy/networks/gaussian_policy.hpp"

#include <cmath>
#include <numbers>
#include <stdexcept>

namespace quadcrl::policy {

namespace {

template <class S>
Eigen::Map<const Eigen::Array<S, 1, Eigen::Dynamic>> row(std::span<const S> v) {
  return {v.data(), static_cast<Eigen::Index>(v.size())};
}

template <class S>
S weight_sum(std::span<const S> w) {
  S total = 0;
  for (S x : w) total += x;
  if (!(total > 0)) throw std::invalid_argument("policy: the batch has no sample with positive weight");
  return total;
}

double inverse_softplus(double y) { return std::log(std::expm1(y)); }

}  // namespace

NetworkSpec PolicySpec::network() const {
  const int outputs = sigma_head == SigmaHead::kSoftplus ? 2 * action_size : action_size;
  return {trunk, observation_size, hidden_size, trunk_size, outputs};
}

void PolicySpec::validate() const {
  network().validate();
  if (!(initial_sigma > sigma_floor) || !(sigma_floor > 0) || !std::isfinite(initial_sigma))
    throw std::invalid_argument("policy: need initial_sigma > sigma_floor > 0");
}

PolicySpec thesis_policy(int observation_size, int action_size) {
  return {Trunk::kLstm, observation_size, action_size, 128, 128, SigmaHead::kSoftplus};
}

PolicySpec mlp_policy(int observation_size, int action_size) {
  return {Trunk::kMlp, observation_size, action_size, 64, 64, SigmaHead::kStateIndependent};
}

template <class S>
GaussianPolicy<S>::GaussianPolicy(const PolicySpec& spec) : spec_((spec.validate(), spec)), net_(spec.network()) {}

template <class S>
std::int64_t GaussianPolicy<S>::parameter_count() const {
  return net_.parameter_count() + (spec_.sigma_head == SigmaHead::kStateIndependent ? spec_.action_size : 0);
}

template <class S>
void GaussianPolicy<S>::initialize(std::span<S> theta, std::uint64_t seed) const {
  if (static_cast<std::int64_t>(theta.size()) != parameter_count())
    throw std::invalid_argument("GaussianPolicy::initialize: θ has the wrong size");
  // A small head: near-zero mean actions and σ ≈ initial_sigma everywhere at first.
  net_.initialize(theta.first(net_.parameter_count()), seed, S(0.01));
  const int a = spec_.action_size;
  if (spec_.sigma_head == SigmaHead::kSoftplus) {
    S* head_bias = theta.data() + net_.parameter_count() - 2 * a;
    for (int j = 0; j < a; ++j) head_bias[a + j] = static_cast<S>(inverse_softplus(spec_.initial_sigma - spec_.sigma_floor));
  } else {
    for (int j = 0; j < a; ++j) theta[net_.parameter_count() + j] = static_cast<S>(std::log(spec_.initial_sigma));
  }
}

template <class S>
void GaussianPolicy<S>::evaluate(const S* theta, const Matrix<S>& observations, int steps, int batch,
                                 std::span<const S> continues, const RecurrentState<S>* initial, PolicyCache<S>& c) const {
  net_.forward(theta, observations, steps, batch, continues, initial, c.net);
  const int a = spec_.action_size;
  c.mean = c.net.output.topRows(a);
  if (spec_.sigma_head == SigmaHead::kSoftplus) {
    const auto z = c.net.output.bottomRows(a).array();
    // softplus(z) = max(z, 0) + log1p(exp(−|z|)), stable for any z
    c.sigma = (z.max(S(0)) + (-z.abs()).exp().log1p() + static_cast<S>(spec_.sigma_floor)).matrix();
    c.sigma_slope = z.logistic().matrix();
  } else {
    const Eigen::Map<const Vector<S>> log_sigma(theta + net_.parameter_count(), a);
    c.sigma_column = log_sigma.array().exp();  // replicating the expression would evaluate it into a temporary
    c.sigma = c.sigma_column.replicate(1, c.mean.cols());
    c.sigma_slope = c.sigma;
  }
}

template <class S>
void GaussianPolicy<S>::backward_through_heads(const S* theta, PolicyCache<S>& c, const Matrix<S>& d_mean,
                                               const Matrix<S>& d_sigma, S* gradient, int truncation_steps) const {
  const int a = spec_.action_size;
  if (spec_.sigma_head == SigmaHead::kSoftplus) {
    c.d_output.resize(2 * a, d_mean.cols());
    c.d_output.topRows(a) = d_mean;
    c.d_output.bottomRows(a) = d_sigma.cwiseProduct(c.sigma_slope);
    net_.backward(theta, c.net, c.d_output, gradient, truncation_steps);
  } else {
    net_.backward(theta, c.net, d_mean, gradient, truncation_steps);
    Eigen::Map<Vector<S>>(gradient + net_.parameter_count(), a) += d_sigma.cwiseProduct(c.sigma_slope).rowwise().sum();
  }
}

template <class S>
double GaussianPolicy<S>::surrogate_gradient(const S* theta, PolicyCache<S>& c, const Matrix<S>& actions,
                                             std::span<const S> advantages, std::span<const S> weights,
                                             std::span<const S> old_log_prob, S* gradient, int truncation_steps) const {
  c.sample_values.resize(actions.cols());
  gaussian_log_prob<S>(c.mean, c.sigma, actions, c.sample_values);
  const S total = weight_sum(weights);
  // coefficient per sample: w·A·ratio / Σw
  auto& coef = c.sample_coefficients;
  coef = row(weights) * row(advantages) * (row<S>(c.sample_values) - row(old_log_prob)).exp() / total;
  const auto diff = (actions - c.mean).array();
  const auto var = c.sigma.array().square();
  c.d_mean = (diff / var).rowwise() * coef;
  c.d_sigma = ((diff.square() / (var * c.sigma.array()) - c.sigma.array().inverse())).rowwise() * coef;
  backward_through_heads(theta, c, c.d_mean, c.d_sigma, gradient, truncation_steps);
  return coef.sum();
}

template <class S>
double GaussianPolicy<S>::mean_error_gradient(const S* theta, PolicyCache<S>& c, const Matrix<S>& actions,
                                              std::span<const S> weights, S* gradient, int truncation_steps) const {
  auto& w = c.sample_coefficients;
  w = row(weights) / weight_sum(weights);
  const auto error = (c.mean - actions).array();
  c.d_mean = (S(2) * error).rowwise() * w;
  c.d_sigma.setZero(c.mean.rows(), c.mean.cols());
  backward_through_heads(theta, c, c.d_mean, c.d_sigma, gradient, truncation_steps);
  return (error.square().colwise().sum() * w).sum();
}

template <class S>
double GaussianPolicy<S>::kl_gradient(const S* theta, PolicyCache<S>& c, const Matrix<S>& old_mean, const Matrix<S>& old_sigma,
                                      std::span<const S> weights, S* gradient) const {
  const S total = weight_sum(weights);
  c.sample_values.resize(old_mean.cols());
  gaussian_kl<S>(old_mean, old_sigma, c.mean, c.sigma, c.sample_values);
  auto& w = c.sample_coefficients;
  w = row(weights) / total;
  const auto var = c.sigma.array().square();
  c.d_mean = ((c.mean - old_mean).array() / var).rowwise() * w;
  c.d_sigma =
      (c.sigma.array().inverse() - (old_sigma.array().square() + (old_mean - c.mean).array().square()) / (var * c.sigma.array()))
          .rowwise() *
      w;
  backward_through_heads(theta, c, c.d_mean, c.d_sigma, gradient);
  return (row<S>(c.sample_values) * w).sum();
}

template <class S>
void GaussianPolicy<S>::fisher_vector_product(const S* theta, PolicyCache<S>& c, std::span<const S> weights, const S* v,
                                              S* out) const {
  const int a = spec_.action_size;
  net_.jvp(theta, c.net, v, c.jv);
  if (spec_.sigma_head == SigmaHead::kSoftplus) {
    c.d_sigma = c.jv.bottomRows(a).cwiseProduct(c.sigma_slope);
  } else {
    const Eigen::Map<const Vector<S>> v_log_sigma(v + net_.parameter_count(), a);
    c.d_sigma = c.sigma_slope.array().colwise() * v_log_sigma.array();
  }
  auto& w = c.sample_coefficients;
  w = row(weights) / weight_sum(weights);
  const auto inv_var = c.sigma.array().square().inverse();
  c.d_mean = (c.jv.topRows(a).array() * inv_var).rowwise() * w;
  c.d_sigma = (S(2) * c.d_sigma.array() * inv_var).rowwise() * w;
  std::fill(out, out + parameter_count(), S(0));
  backward_through_heads(theta, c, c.d_mean, c.d_sigma, out);
}

template <class S>
void gaussian_log_prob(const Matrix<S>& mean, const Matrix<S>& sigma, const Matrix<S>& actions, std::span<S> out) {
  const S half_log_2pi = static_cast<S>(0.5 * std::log(2.0 * std::numbers::pi));
  const auto z = (actions - mean).array() / sigma.array();
  Eigen::Map<Eigen::Array<S, 1, Eigen::Dynamic>>(out.data(), mean.cols()) =
      (S(-0.5) * z.square() - sigma.array().log() - half_log_2pi).colwise().sum();
}

template <class S>
void gaussian_kl(const Matrix<S>& m0, const Matrix<S>& s0, const Matrix<S>& m1, const Matrix<S>& s1, std::span<S> out) {
  const auto v1 = s1.array().square();
  Eigen::Map<Eigen::Array<S, 1, Eigen::Dynamic>>(out.data(), m0.cols()) =
      ((s1.array() / s0.array()).log() + (s0.array().square() + (m0 - m1).array().square()) / (S(2) * v1) - S(0.5))
          .colwise()
          .sum();
}

template <class S>
double gaussian_mean_entropy(const Matrix<S>& sigma, std::span<const S> weights) {
  const double per_dim = 0.5 * std::log(2.0 * std::numbers::pi * std::numbers::e);
  const auto entropy = (sigma.array().log() + static_cast<S>(per_dim)).colwise().sum();
  return static_cast<double>((entropy * row(weights)).sum() / weight_sum(weights));
}

template class GaussianPolicy<float>;
template class GaussianPolicy<double>;
template void gaussian_log_prob<float>(const Matrix<float>&, const Matrix<float>&, const Matrix<float>&, std::span<float>);
template void gaussian_log_prob<double>(const Matrix<double>&, const Matrix<double>&, const Matrix<double>&, std::span<double>);
template void gaussian_kl<float>(const Matrix<float>&, const Matrix<float>&, const Matrix<float>&, const Matrix<float>&,
                                 std::span<float>);
template void gaussian_kl<double>(const Matrix<double>&, const Matrix<double>&, const Matrix<double>&, const Matrix<double>&,
                                  std::span<double>);
template double gaussian_mean_entropy<float>(const Matrix<float>&, std::span<const float>);
template double gaussian_mean_entropy<double>(const Matrix<double>&, std::span<const double>);

}  // namespace quadcrl::policy
