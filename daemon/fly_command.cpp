#include "daemon/fly_command.hpp"

#include <cstdio>
#include <iostream>
#include <sstream>

#include "daemon/atomic_file.hpp"
#include "daemon/plot.hpp"
#include "sim/baseline_controllers.hpp"

namespace quadcrl::daemon {

void add_fly_command(CLI::App& app) {
  auto options = std::make_shared<FlyOptions>();
  CLI::App* fly = app.add_subcommand("fly", "Fly a controller through one episode and print the flight metrics");
  fly->add_option("--task", options->task, "hover | pole | pole-free")->capture_default_str();
  fly->add_option("--controller", options->controller, "none | pid | onboard")->capture_default_str();
  fly->add_option("--seconds", options->seconds, "Flight duration (s); flies on past leaving the square")
      ->capture_default_str()->check(CLI::PositiveNumber);
  fly->add_option("--wind", options->wind_n, "Constant wind force FX,FY,FZ (N, NED world axes)")->delimiter(',')->expected(3);
  fly->add_option("--gusts", options->gusts_n, "Gust force σ per horizontal axis (N, Ornstein-Uhlenbeck, τ = 1 s)")
      ->check(CLI::NonNegativeNumber);
  fly->add_option("--actuator-noise", options->actuator_noise, "Relative σ of the motor commands")->check(CLI::Range(0.0, 0.99));
  fly->add_option("--seed", options->seed, "Seed of the initial state and the disturbances")->capture_default_str();
  fly->add_option("--start", options->start_m, "Start position X,Y (m) relative to the target")->delimiter(',')->expected(2);
  fly->add_option("--physics", options->physics, "ode | cvode (the reference model; hover only)")->capture_default_str();
  fly->add_flag("--json", options->json, "Print one JSON object instead of a table");
  fly->add_option("--trajectory", options->trajectory_csv, "Write the trajectory as CSV to this file");
  fly->add_option("--plot", options->plot_png, "Draw the path and x(t), y(t) into this PNG");
  fly->callback([options] {
    const int code = run_fly(*options);
    if (code != 0) throw CLI::RuntimeError(code);
  });
}

sim::TaskConfig task_config_from(const FlyOptions& o) {
  sim::TaskConfig c;
  c.kind = sim::parse_task_kind(o.task);
  c.physics = sim::parse_physics_backend(o.physics);
  c.episode_s = o.seconds;
  if (!o.wind_n.empty()) c.disturbance.wind_force_n = {o.wind_n[0], o.wind_n[1], o.wind_n[2]};
  c.disturbance.gust_sigma_n = o.gusts_n;
  c.disturbance.actuator_noise = o.actuator_noise;
  if (!o.start_m.empty()) {
    c.start_x_m = o.start_m[0];
    c.start_y_m = o.start_m[1];
  }
  c.validate();
  return c;
}

nlohmann::json metrics_json(const sim::FlightMetrics& m) {
  return {{"survived_s", m.survived_s},
          {"left_area_at_s", m.left_area_at_s ? nlohmann::json(*m.left_area_at_s) : nlohmann::json(nullptr)},
          {"absement_x", m.absement_x},
          {"absement_y", m.absement_y},
          {"stability_x", m.stability_x},
          {"stability_y", m.stability_y},
          {"sigma_x", m.sigma_x},
          {"sigma_y", m.sigma_y},
          {"episode_return", m.episode_return}};
}

std::string trajectory_csv(const sim::Flight& flight) {
  std::ostringstream csv;
  csv.precision(9);
  csv << "time_s,x_m,y_m,altitude_m,roll_rad,pitch_rad,yaw_rad,ax_cmd_mps2,ay_cmd_mps2,reward\n";
  for (const auto& s : flight.samples)
    csv << s.time_s << ',' << s.x_m << ',' << s.y_m << ',' << s.altitude_m << ',' << s.roll_rad << ',' << s.pitch_rad
        << ',' << s.yaw_rad << ',' << s.ax_cmd_mps2 << ',' << s.ay_cmd_mps2 << ',' << s.reward << '\n';
  return csv.str();
}

namespace {

void print_table(const FlyOptions& o, const sim::FlightMetrics& m) {
  std::printf("quadcrl fly: task %s, controller %s, %.1f s, seed %llu, physics %s\n", o.task.c_str(),
              o.controller.c_str(), o.seconds, static_cast<unsigned long long>(o.seed), o.physics.c_str());
  std::printf("  %-18s %12.3f s%s\n", "survived", m.survived_s, m.survived_s < o.seconds ? "  (terminal state reached)" : "");
  if (m.left_area_at_s) std::printf("  %-18s %12.3f s\n", "left square at", *m.left_area_at_s);
  std::printf("  %-18s %12.4f m·s   %-10s %10.4f m·s\n", "absement x", m.absement_x, "y", m.absement_y);
  std::printf("  %-18s %12.4f m·s\n", "absement x + y", m.absement_x + m.absement_y);
  std::printf("  %-18s %12.4f m·s   %-10s %10.4f m·s\n", "stability x", m.stability_x, "y", m.stability_y);
  std::printf("  %-18s %12.4f m     %-10s %10.4f m\n", "sigma x", m.sigma_x, "y", m.sigma_y);
  std::printf("  %-18s %12.2f\n", "episode return", m.episode_return);
}

}  // namespace

int run_fly(const FlyOptions& o) {
  const sim::TaskConfig config = task_config_from(o);
  sim::QuadTask task(config);
  const auto controller = sim::make_baseline_controller(o.controller, task.spec().control_period_s);
  const sim::Flight flight = sim::fly(task, *controller, o.seed);

  if (!o.trajectory_csv.empty()) write_file_atomically(o.trajectory_csv, trajectory_csv(flight));
  if (!o.plot_png.empty()) {
    const std::string title = o.task + ", controller " + o.controller + ", seed " + std::to_string(o.seed);
    plot_flight(flight, config.area_half_width_m, title, o.plot_png);
  }
  if (o.json) {
    nlohmann::json out = metrics_json(flight.metrics);
    if (!o.plot_png.empty()) out["plot"] = o.plot_png;
    if (!o.trajectory_csv.empty()) out["trajectory"] = o.trajectory_csv;
    std::cout << out.dump() << '\n';
  } else {
    print_table(o, flight.metrics);
    if (!o.trajectory_csv.empty()) std::printf("  trajectory: %s\n", o.trajectory_csv.c_str());
    if (!o.plot_png.empty()) std::printf("  plot: %s\n", o.plot_png.c_str());
  }
  return 0;
}

}  // namespace quadcrl::daemon
