// The teacher's reaction delay, estimated from its demonstration: a pilot's
// command at step t answers what it saw at t − d. For every lag d in [0, max_steps] each
// axis's command (x → pitch, y → roll, z → vertical speed) is fitted by least squares from
// the position error and its last step d samples earlier, c_t ≈ a e_{t−d} + b (e_{t−d} −
// e_{t−d−1}) + c; the lag whose fits leave the least squared residual is the estimate.
// Saturated commands (|c| ≥ 0.99) and zero ones (a stick at rest or in its dead zone, or the
// plane not flown) say nothing about the lag and are left out. Not thread-safe.
#pragma once

#include <array>
#include <span>
#include <vector>

#include "policy/soiam/data_pool.hpp"

namespace quadcrl::policy::soiam {

struct DelayEstimate {
  int steps = 0;                 // the lag that explains the commands best
  std::vector<double> residual;  // per lag: the fits' mean squared residual (commands²)
  std::int64_t pairs = 0;        // command–error pairs at the best lag
};

class TeacherDelayEstimator {
 public:
  explicit TeacherDelayEstimator(int max_steps = 20);  // 1 s at 20 Hz
  // Each episode's first max_steps + 1 samples only serve as the past of later ones.
  // One episode's successive samples (the lags never span two episodes).
  void add(std::span<const Sample> episode);
  // Throws std::invalid_argument when no lag has enough pairs (fewer than 30 per axis fitted).
  DelayEstimate estimate() const;

 private:
  static constexpr int kAxes = 3, kTerms = 3;
  // The normal equations of one axis's fit at one lag: Σ φφᵀ, Σ φc, Σ c², count.
  struct Sums {
    std::array<double, kTerms * kTerms> xx{};
    std::array<double, kTerms> xc{};
    double cc = 0;
    std::int64_t n = 0;
    double residual() const;  // the least squares residual Σ (c − φᵀβ)²
  };
  std::vector<std::array<Sums, kAxes>> sums_;  // per lag
};

}  // namespace quadcrl::policy::soiam
