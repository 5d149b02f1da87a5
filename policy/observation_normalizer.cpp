#include "policy/observation_normalizer.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace quadcrl::policy {

ObservationNormalizer::ObservationNormalizer(int size) : mean_(Eigen::VectorXd::Zero(size)), m2_(Eigen::VectorXd::Zero(size)) {}

Eigen::VectorXd ObservationNormalizer::variance() const {
  if (count_ < 2) return Eigen::VectorXd::Ones(mean_.size());
  return m2_ / count_;
}

void ObservationNormalizer::update(const Eigen::MatrixXd& x) {
  if (x.rows() != mean_.size()) throw std::invalid_argument("ObservationNormalizer::update: wrong observation size");
  const double n = static_cast<double>(x.cols());
  if (n == 0) return;
  const Eigen::VectorXd batch_mean = x.rowwise().mean();
  const Eigen::VectorXd batch_m2 = (x.colwise() - batch_mean).rowwise().squaredNorm();
  const double total = count_ + n;
  const Eigen::VectorXd delta = batch_mean - mean_;
  mean_ += delta * (n / total);
  m2_ += batch_m2 + delta.cwiseAbs2() * (count_ * n / total);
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
