#include "policy/soiam/teacher_delay.hpp"

#include <Eigen/Dense>
#include <cmath>
#include <stdexcept>
#include <string>

namespace quadcrl::policy::soiam {

namespace {

constexpr double kSaturated = 0.99;
constexpr std::int64_t kMinPairs = 30;

float error_of(const Sample& s, int axis) { return axis == 0 ? s.ex : axis == 1 ? s.ey : s.ez; }
float command_of(const Sample& s, int axis) { return axis == 0 ? s.pitch : axis == 1 ? s.roll : s.vertical; }

}  // namespace

double TeacherDelayEstimator::Sums::residual() const {
  const Eigen::Map<const Eigen::Matrix<double, kTerms, kTerms, Eigen::RowMajor>> a(xx.data());
  const Eigen::Map<const Eigen::Vector<double, kTerms>> b(xc.data());
  const Eigen::Vector<double, kTerms> beta = a.ldlt().solve(b);
  return std::max(0.0, cc - beta.dot(b));  // Σc² − βᵀXᵀc at the optimum
}

TeacherDelayEstimator::TeacherDelayEstimator(int max_steps) {
  if (max_steps < 0 || max_steps > kMaxTeacherDelaySteps)
    throw std::invalid_argument("teacher delay: max steps must be in [0, " + std::to_string(kMaxTeacherDelaySteps) + "]");
  sums_.resize(static_cast<std::size_t>(max_steps) + 1);
}

void TeacherDelayEstimator::add(std::span<const Sample> episode) {
  const auto n = static_cast<std::ptrdiff_t>(episode.size());
  for (std::ptrdiff_t lag = 0; lag < static_cast<std::ptrdiff_t>(sums_.size()); ++lag)
    for (int axis = 0; axis < kAxes; ++axis) {
      Sums& s = sums_[static_cast<std::size_t>(lag)][axis];
      // The same steps for every lag, so that their residuals compare.
      for (auto t = static_cast<std::ptrdiff_t>(sums_.size()); t < n; ++t) {
        const double c = command_of(episode[t], axis);
        if (c == 0 || std::abs(c) >= kSaturated) continue;
        const double e = error_of(episode[t - lag], axis), step = e - error_of(episode[t - lag - 1], axis);
        const std::array<double, kTerms> phi{e, step, 1.0};
        for (int i = 0; i < kTerms; ++i) {
          for (int j = 0; j < kTerms; ++j) s.xx[i * kTerms + j] += phi[i] * phi[j];
          s.xc[i] += phi[i] * c;
        }
        s.cc += c * c;
        ++s.n;
      }
    }
}

DelayEstimate TeacherDelayEstimator::estimate() const {
  DelayEstimate out;
  double best = INFINITY;
  for (std::size_t lag = 0; lag < sums_.size(); ++lag) {
    double residual = 0;
    std::int64_t pairs = 0;
    for (const Sums& s : sums_[lag]) {
      if (s.n < kMinPairs) continue;  // an axis not flown
      residual += s.residual();
      pairs += s.n;
    }
    out.residual.push_back(pairs > 0 ? residual / static_cast<double>(pairs) : INFINITY);
    if (pairs > 0 && out.residual.back() < best) {
      best = out.residual.back();
      out.steps = static_cast<int>(lag);
      out.pairs = pairs;
    }
  }
  if (!std::isfinite(best))
    throw std::invalid_argument("teacher delay: the demonstration has too few unsaturated commands to fit");
  return out;
}

}  // namespace quadcrl::policy::soiam
