// Generalised advantage estimation (Schulman et al. 2016) over one environment's steps,
// episodes back to back, with the two episode endings told apart:
//   kTerminated — a terminal state: nothing follows, no bootstrap;
//   kTruncated  — the time limit: the episode could have gone on, bootstrap from V(s_T).
#pragma once

#include <cstdint>
#include <span>

#include "policy/trpo/reducer.hpp"

namespace quadcrl::policy {

enum class StepEnd : std::uint8_t { kNone, kTerminated, kTruncated };

struct GaeConfig {
  double gamma = 0.995;  // discount
  double lambda = 0.97;  // GAE λ (Schulman et al. 2016, §6: 0.96–0.99 for locomotion)
};

// For step t: δ_t = r_t + γ V_{t+1} − V_t (V_{t+1} = values[t+1] within an episode,
// bootstrap[t] at a truncation, 0 at termination); A_t = Σ (γλ)^k δ_{t+k} within the episode.
// Also the discounted Monte-Carlo return R_t (bootstrapped at truncation) — the value target
// of thesis §4.5.2. The last step must end an episode. Throws std::invalid_argument on
// mismatched sizes or an unfinished last episode.
void generalized_advantages(std::span<const double> rewards, std::span<const double> values, std::span<const double> bootstrap,
                            std::span<const StepEnd> ends, const GaeConfig& config, std::span<double> advantages,
                            std::span<double> returns);

// Shifts and scales `values` (weighted by `weights`) to mean 0 and standard deviation 1 — over
// every worker's values when a reducer is given.
void normalize_weighted(std::span<float> values, std::span<const float> weights, Reducer* reducer = nullptr);

}  // namespace quadcrl::policy
