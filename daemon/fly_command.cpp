#include "daemon/fly_command.hpp"

#include <cstdio>
#include <iostream>
#include <sstream>

#include "daemon/plot.hpp"
#include "policy/atomic_file.hpp"
#include "sim/baseline_controllers.hpp"
#include "workers/policy_controller.hpp"

namespace quadcrl::daemon {

void add_fly_command(CLI::App& app) {
  auto options = std::make_shared<FlyOptions>();
  CLI::App* fly = app.add_subcommand("fly", "Fly a controller through one episode and print the flight metrics");
  add_env_options(*fly, options->env, kQuadTasks);
  fly->add_option("--controller", options->controller, "none | pid | onboard | policy:CHECKPOINT")->capture_default_str();
  fly->add_option("--seed", options->seed, "Seed of the initial state and the disturbances")->capture_default_str();
  fly->add_flag("--json", options->json, "Print one JSON object instead of a table");
  fly->add_option("--trajectory", options->trajectory_csv, "Write the trajectory as CSV to this file");
  fly->add_option("--plot", options->plot_png, "Draw the path and x(t), y(t) into this PNG");
  fly->callback([options] {
    const int code = run_fly(*options);
    if (code != 0) throw CLI::RuntimeError(code);
  });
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

void print_metrics_table(const sim::FlightMetrics& m, double seconds) {
  std::printf("  %-18s %12.3f s%s\n", "survived", m.survived_s, m.survived_s < seconds ? "  (terminal state reached)" : "");
  if (m.left_area_at_s) std::printf("  %-18s %12.3f s\n", "left square at", *m.left_area_at_s);
  std::printf("  %-18s %12.4f m·s   %-10s %10.4f m·s\n", "absement x", m.absement_x, "y", m.absement_y);
  std::printf("  %-18s %12.4f m·s\n", "absement x + y", m.absement_x + m.absement_y);
  std::printf("  %-18s %12.4f m·s   %-10s %10.4f m·s\n", "stability x", m.stability_x, "y", m.stability_y);
  std::printf("  %-18s %12.4f m     %-10s %10.4f m\n", "sigma x", m.sigma_x, "y", m.sigma_y);
  std::printf("  %-18s %12.3f\n", "episode return", m.episode_return);
}

namespace {

std::unique_ptr<sim::Controller> make_controller(const std::string& name, const sim::EnvSpec& spec) {
  const std::string prefix = "policy:";
  if (name.rfind(prefix, 0) == 0)
    return std::make_unique<workers::PolicyController>(policy::load_checkpoint(name.substr(prefix.size())), spec);
  return sim::make_baseline_controller(name, spec.control_period_s);
}

}  // namespace

int run_fly(const FlyOptions& o) {
  const sim::TaskConfig config = sim::quad_task_config(o.env.task, o.env.to_env_options());
  sim::QuadTask task(config);
  const auto controller = make_controller(o.controller, task.spec());
  const sim::Flight flight = sim::fly(task, *controller, o.seed);

  if (!o.trajectory_csv.empty()) policy::write_file_atomically(o.trajectory_csv, trajectory_csv(flight));
  if (!o.plot_png.empty()) {
    const std::string title = o.env.task + ", controller " + o.controller + ", seed " + std::to_string(o.seed);
    plot_flight(flight, config.area_half_width_m, title, o.plot_png);
  }
  if (o.json) {
    nlohmann::json out = metrics_json(flight.metrics);
    if (!o.plot_png.empty()) out["plot"] = o.plot_png;
    if (!o.trajectory_csv.empty()) out["trajectory"] = o.trajectory_csv;
    std::cout << out.dump() << '\n';
    return 0;
  }
  std::printf("quadcrl fly: task %s, controller %s, %.1f s, seed %llu, physics %s\n", o.env.task.c_str(),
              o.controller.c_str(), o.env.seconds, static_cast<unsigned long long>(o.seed), o.env.physics.c_str());
  print_metrics_table(flight.metrics, o.env.seconds);
  if (!o.trajectory_csv.empty()) std::printf("  trajectory: %s\n", o.trajectory_csv.c_str());
  if (!o.plot_png.empty()) std::printf("  plot: %s\n", o.plot_png.c_str());
  return 0;
}

}  // namespace quadcrl::daemon
