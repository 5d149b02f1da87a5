#include "sim/quadcopter/flight_metrics.hpp"

#include <cmath>
#include <numeric>

namespace quadcrl::sim {

double absement(const std::vector<double>& p, double dt_s) {
  double sum = 0.0;
  for (std::size_t i = 1; i < p.size(); ++i) sum += 0.5 * (std::abs(p[i - 1]) + std::abs(p[i])) * dt_s;
  return sum;
}

double standard_deviation(const std::vector<double>& v) {
  if (v.size() < 2) return 0.0;
  const double mean = std::accumulate(v.begin(), v.end(), 0.0) / static_cast<double>(v.size());
  double sq = 0.0;
  for (double x : v) sq += (x - mean) * (x - mean);
  return std::sqrt(sq / static_cast<double>(v.size()));
}

double stability(const std::vector<double>& p, double dt_s, double window_s) {
  const auto per_window = static_cast<std::size_t>(std::llround(window_s / dt_s));
  std::vector<double> window_absements;
  // Consecutive windows share their boundary sample; a trailing partial window is dropped.
  for (std::size_t start = 0; per_window > 0 && start + per_window < p.size(); start += per_window) {
    const std::vector<double> window(p.begin() + static_cast<std::ptrdiff_t>(start),
                                     p.begin() + static_cast<std::ptrdiff_t>(start + per_window + 1));
    window_absements.push_back(absement(window, dt_s));
  }
  return standard_deviation(window_absements);
}

void add_position_metrics(const std::vector<TrajectorySample>& samples, FlightMetrics& m) {
  if (samples.size() < 2) return;
  const double dt = samples[1].time_s - samples[0].time_s;
  std::vector<double> x, y;
  x.reserve(samples.size());
  y.reserve(samples.size());
  for (const auto& s : samples) {
    x.push_back(s.x_m);
    y.push_back(s.y_m);
  }
  m.absement_x = absement(x, dt);
  m.absement_y = absement(y, dt);
  m.stability_x = stability(x, dt);
  m.stability_y = stability(y, dt);
  m.sigma_x = standard_deviation(x);
  m.sigma_y = standard_deviation(y);
}

}  // namespace quadcrl::sim
