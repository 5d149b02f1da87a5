// `quadcrl fly`: flies a controller through one episode of a task and prints the thesis's
// flight metrics, as a table or as one JSON object.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "sim/flight_runner.hpp"
#include "sim/quad_task.hpp"

namespace quadcrl::daemon {

struct FlyOptions {
  std::string task = "hover";
  std::string controller = "pid";
  double seconds = 40.0;
  std::vector<double> wind_n;   // FX,FY,FZ
  double gusts_n = 0.0;         // σ of the gust force per horizontal axis
  double actuator_noise = 0.0;  // relative σ of each motor command
  std::uint64_t seed = 1;
  std::vector<double> start_m;  // X,Y
  std::string physics = "ode";
  bool json = false;
  std::string trajectory_csv;
  std::string plot_png;
};

// Registers the `fly` subcommand on `app`; its callback runs the flight.
void add_fly_command(CLI::App& app);

// The task configuration an options set describes; throws std::invalid_argument.
sim::TaskConfig task_config_from(const FlyOptions& options);
// Runs the whole command; returns the process exit code.
int run_fly(const FlyOptions& options);

// The documented JSON object of a flight: survived_s, left_area_at_s (null if never),
// absement_x, absement_y, stability_x, stability_y, sigma_x, sigma_y, episode_return.
nlohmann::json metrics_json(const sim::FlightMetrics& metrics);
std::string trajectory_csv(const sim::Flight& flight);

}  // namespace quadcrl::daemon
