// The thesis's flight metrics over a recorded trajectory (§3.5.1, §5.4.1):
//   precision  = absement ∫|e| dt per axis, m·s (trapezoid rule over the samples);
//   stability  = standard deviation of the absement of consecutive 3-s sub-trajectories;
//   σ_x, σ_y   = standard deviation of the position.
#pragma once

#include <array>
#include <optional>
#include <vector>

namespace quadcrl::sim {

// One sample per control step (and one at t = 0), positions relative to the target.
struct TrajectorySample {
  double time_s = 0.0;
  double x_m = 0.0, y_m = 0.0, altitude_m = 0.0;
  double roll_rad = 0.0, pitch_rad = 0.0, yaw_rad = 0.0;
  double target_x_m = 0.0, target_y_m = 0.0, target_altitude_m = 0.0;  // world frame
  std::array<double, 4> action{};                                      // the controller's action (the task's first action_size)
  double reward = 0.0;
  // Pole tasks: the pole's top, x and y relative to the target like x_m, y_m; altitude above ground.
  struct PoleTop {
    double x_m = 0.0, y_m = 0.0, altitude_m = 0.0;
  };
  std::optional<PoleTop> pole_top;
};

struct FlightMetrics {
  double survived_s = 0.0;                      // time of the first terminal state, or the whole flight
  std::optional<double> left_area_at_s;         // when it first left the square, if it did
  double absement_x = 0.0, absement_y = 0.0;    // m·s
  double stability_x = 0.0, stability_y = 0.0;  // m·s
  double sigma_x = 0.0, sigma_y = 0.0;          // m
  double episode_return = 0.0;                  // Σ reward up to and including the first terminal step
};

inline constexpr double kStabilityWindow_s = 3.0;

// Absement and the two standard deviations of one axis; `positions` sampled every `dt_s`.
double absement(const std::vector<double>& positions, double dt_s);
double stability(const std::vector<double>& positions, double dt_s, double window_s = kStabilityWindow_s);
double standard_deviation(const std::vector<double>& values);

// Fills the position metrics of `metrics` from `samples` (evenly spaced, first at t = 0).
void add_position_metrics(const std::vector<TrajectorySample>& samples, FlightMetrics& metrics);

}  // namespace quadcrl::sim
