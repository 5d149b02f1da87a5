#include "policy/networks/observation_normalizer.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace quadcrl::policy {

ObservationNormalizer::ObservationNormalizer(int size) : mean_(Eigen::VectorXd::Zero(size)), m2_(Eigen::VectorXd::Zero(size)) {}

Eigen::VectorXd ObservationNormalizer::variance() const {
  if (count_ < 2) return Eigen::VectorXd::Ones(mean_.size());
  return m2_ / count_;
}

void ObservationNormalizer::update(const Eigen::MatrixXd& x, Reducer* reducer) {
  if (x.rows() != mean_.size()) throw std::invalid_argument("ObservationNormalizer::update: wrong observation size");
  // Sums of x − mean_ and (x − mean_)²: shifted by the current mean (the same in every
  // worker) so that they can be summed across workers without losing precision.
  const Eigen::Index d = mean_.size();
  Eigen::VectorXd sums(2 * d + 1);
  const Eigen::MatrixXd shifted = x.colwise() - mean_;
  sums.head(d) = shifted.rowwise().sum();
  sums.segment(d, d) = shifted.rowwise().squaredNorm();
  sums[2 * d] = static_cast<double>(x.cols());
  if (reducer) reducer->sum({sums.data(), static_cast<std::size_t>(sums.size())});
  const double n = sums[2 * d];
  if (n == 0) return;
  const Eigen::VectorXd delta = sums.head(d) / n;  // batch mean − mean_
  const Eigen::VectorXd batch_m2 = sums.segment(d, d) - n * delta.cwiseAbs2();
  const double total = count_ + n;
  mean_ += delta * (n / total);
  m2_ += batch_m2.cwiseMax(0.0) + delta.cwiseAbs2() * (count_ * n / total);
  count_ = total;
}

void ObservationNormalizer::normalize(std::span<const double> o, std::span<float> out) const {
  const bool have_stats = count_ >= 2;
  for (Eigen::Index k = 0; k < mean_.size(); ++k) {
    const double sd = have_stats ? std::sqrt(m2_[k] / count_) + 1e-8 : 1.0;
    out[k] = static_cast<float>(std::clamp((o[k] - (have_stats ? mean_[k] : 0.0)) / sd, -kClip, kClip));
  }
}

void ObservationNormalizer::restore(double count, const Eigen::VectorXd& mean, const Eigen::VectorXd& m2) {
  if (!(count >= 0) || !std::isfinite(count) || mean.size() != m2.size() || !mean.allFinite() || !m2.allFinite() ||
      (m2.array() < 0).any())
    throw std::invalid_argument("ObservationNormalizer::restore: inconsistent statistics");
  count_ = count;
  mean_ = mean;
  m2_ = m2;
}

}  // namespace quadcrl::policy
