#include "daemon/client/demo_command.hpp"

#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <system_error>

#include "policy/io/atomic_file.hpp"
#include "sim/pilots/joystick.hpp"
#include "sim/pilots/scripted_pilot.hpp"
#include "workers/demos/demo_recorder.hpp"
#include "workers/jobs/command_options.hpp"
#include "workers/jobs/env_options.hpp"

namespace quadcrl::daemon {

namespace {

struct DemoOptions {
  workers::EnvCliOptions env;
  std::string pilot = "scripted";
  std::string device;  // joystick; empty: the first /dev/input/js*
  sim::ScriptedPilotConfig scripted;
  std::vector<double> pilot_gains;  // KP,KD; empty: the pilot's defaults
  std::string planes = "separate";
  workers::RecordOptions record;
  std::string out;
};

sim::PilotPlane pilot_plane(policy::soiam::Planes p) {
  return p == policy::soiam::Planes::kXy  ? sim::PilotPlane::kXy
         : p == policy::soiam::Planes::kZ ? sim::PilotPlane::kZ
                                          : sim::PilotPlane::kBoth;
}

void print_summary(const std::vector<workers::DemoEpisode>& episodes, const std::string& out) {
  std::map<std::string, std::size_t> samples;
  for (const auto& e : episodes) samples[policy::soiam::planes_name(e.plane)] += e.samples.size();
  std::printf("quadcrl demo: %zu episodes recorded into %s\n", episodes.size(), out.c_str());
  for (const auto& [plane, n] : samples) std::printf("  %-5s %8zu samples\n", plane.c_str(), n);
}

void run_demo_record(DemoOptions& o) {
  o.env.seconds = o.record.episode_s;
  sim::TaskConfig config = sim::quad_task_config("hover", o.env.to_env_options());
  config.command = sim::CommandInterface::kDrone;
  o.record.planes = workers::parse_demo_planes(o.planes);
  if (!o.pilot_gains.empty()) {
    o.scripted.position_gain_per_s2 = o.pilot_gains[0];
    o.scripted.velocity_gain_per_s = o.pilot_gains[1];
  }

  std::map<policy::soiam::Planes, std::unique_ptr<sim::Controller>> pilots;
  if (o.pilot == "joystick") {
    o.record.real_time = true;
    o.record.planes = workers::DemoPlanes::kBoth;  // a human flies both sticks
    const std::string device = o.device.empty() ? sim::find_joystick_device() : o.device;
    pilots[policy::soiam::Planes::kBoth] = std::make_unique<sim::JoystickPilot>(sim::Joystick::open(device));
    std::fprintf(stderr, "quadcrl demo: flying with the game pad %s in real time for %.0f s\n", device.c_str(), o.record.seconds);
  }
  const double period_s = 1.0 / config.control_rate_hz;
  const workers::PilotFor pilot_for = [&](policy::soiam::Planes plane) -> sim::Controller& {
    auto& p = pilots[o.pilot == "joystick" ? policy::soiam::Planes::kBoth : plane];
    if (!p) p = std::make_unique<sim::ScriptedPilot>(period_s, pilot_plane(plane), o.scripted);
    return *p;
  };
  // Every episode goes to <out>.partial as soon as it is flown (a crash or an unplugged
  // pad loses at most the episode in flight); the whole file replaces <out> at the end.
  const std::string partial = o.out + ".partial";
  std::ofstream saved(partial, std::ios::trunc);
  if (!saved) throw std::system_error(errno, std::generic_category(), "cannot write " + partial);
  saved << workers::demonstration_csv_header();
  // Progress: redrawn on a terminal; in a log, a line per tenth.
  const bool terminal = ::isatty(STDERR_FILENO) == 1;
  int tenths_shown = 0;
  const workers::EpisodeDone done = [&](const workers::DemoEpisode& e, double flown_s) {
    saved << workers::demonstration_csv_rows(e) << std::flush;
    if (!saved) throw std::system_error(errno, std::generic_category(), "cannot write " + partial);
    const bool last = flown_s >= o.record.seconds - 1e-9;
    if (terminal) {
      std::fprintf(stderr, "\rquadcrl demo: %6.0f / %.0f s flown%s", flown_s, o.record.seconds, last ? "\n" : "");
    } else if (const int tenths = static_cast<int>(10 * flown_s / o.record.seconds); tenths > tenths_shown || last) {
      tenths_shown = tenths;
      std::fprintf(stderr, "quadcrl demo: %.0f / %.0f s flown\n", flown_s, o.record.seconds);
    }
  };
  std::vector<workers::DemoEpisode> episodes;
  try {
    episodes = workers::record_demonstration(config, pilot_for, o.record, done);
  } catch (const std::exception& e) {
    throw std::runtime_error(std::string(e.what()) + " (the episodes flown so far are in " + partial + ")");
  }
  std::string csv = workers::demonstration_csv_header();
  for (const auto& e : episodes) csv += workers::demonstration_csv_rows(e);
  policy::write_file_atomically(o.out, csv);
  saved.close();
  std::filesystem::remove(partial);
  print_summary(episodes, o.out);
}

}  // namespace

void add_demo_command(CLI::App& app) {
  CLI::App* demo = app.add_subcommand("demo", "Demonstrations for SOIAM");
  demo->require_subcommand(1);
  auto o = std::make_shared<DemoOptions>();
  CLI::App* record = demo->add_subcommand("record", "Fly hover demonstrations and record the state-command pairs as CSV");
  workers::add_env_options(*record, o->env, {"hover"});
  record->remove_option(record->get_option("--seconds"));
  record->add_option("--seconds", o->record.seconds, "Seconds of demonstration in all")
      ->check(CLI::Range(0.05, 1e6))
      ->capture_default_str();
  record->add_option("--episode-seconds", o->record.episode_s, "Seconds per episode (each from a random start)")
      ->check(CLI::Range(0.05, 1e6))
      ->capture_default_str();
  record->add_option("--pilot", o->pilot, "scripted | joystick")
      ->check(CLI::IsMember({"scripted", "joystick"}))
      ->capture_default_str();
  record->add_option("--pilot-delay", o->scripted.reaction_delay_s, "The scripted pilot's reaction delay (s)")
      ->check(CLI::Range(0.0, 3.0))
      ->capture_default_str();
  record
      ->add_option("--pilot-gains", o->pilot_gains,
                   "The scripted pilot's position and velocity gains KP,KD (1/s², 1/s; default 2,2)")
      ->expected(2)
      ->delimiter(',')
      ->check(CLI::Range(0.0, 100.0));
  record->add_option("--device", o->device, "Joystick device (default: the first /dev/input/js*)");
  record->add_option("--planes", o->planes, "separate (XY and Z in their own episodes, as the thesis did) | xy | z | both")
      ->check(CLI::IsMember({"separate", "xy", "z", "both"}))
      ->capture_default_str();
  record->add_option("--start-radius", o->record.start_radius_m, "XY starts: uniform in a disc of this radius (m)")
      ->capture_default_str();
  record->add_option("--start-altitude", o->record.start_altitude_m, "Z starts: uniform within ± this (m)")
      ->capture_default_str();
  record->add_option("--seed", o->record.seed, "Episode k starts from seed + k")->capture_default_str();
  record->add_option("--out", o->out, "The demonstration CSV")->required();
  record->callback([o] { run_demo_record(*o); });
}

}  // namespace quadcrl::daemon
