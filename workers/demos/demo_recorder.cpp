#include "workers/demos/demo_recorder.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <numbers>
#include <random>
#include <stdexcept>
#include <thread>

namespace quadcrl::workers {

namespace {

using policy::soiam::Planes;

Planes episode_plane(DemoPlanes planes, int episode) {
  switch (planes) {
    case DemoPlanes::kXy:
      return Planes::kXy;
    case DemoPlanes::kZ:
      return Planes::kZ;
    case DemoPlanes::kBoth:
      return Planes::kBoth;
    case DemoPlanes::kSeparate:
      return episode % 3 == 2 ? Planes::kZ : Planes::kXy;
  }
  return Planes::kBoth;
}

// Moves the target so that the quadcopter starts away from it.
void random_start(sim::QuadTask& task, Planes plane, const RecordOptions& o, std::mt19937_64& rng) {
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  const sim::QuadTask::Target t = task.target();
  double dx = 0, dy = 0, dz = 0;
  if (plane != Planes::kZ) {
    const double r = o.start_radius_m * std::sqrt(unit(rng)), angle = 2 * std::numbers::pi * unit(rng);
    dx = r * std::cos(angle);
    dy = r * std::sin(angle);
  }
  if (plane != Planes::kXy) dz = o.start_altitude_m * (2 * unit(rng) - 1);
  task.set_target(t.x_m + dx, t.y_m + dy, t.altitude_m + dz);
}

DemoEpisode fly_episode(sim::QuadTask& task, sim::Controller& pilot, Planes plane, int episode, double seconds,
                        const RecordOptions& o) {
  const sim::EnvSpec& spec = task.spec();
  std::vector<double> observation(spec.observation_size), action(spec.action_size, 0.0);
  const std::uint64_t seed = o.seed + static_cast<std::uint64_t>(episode);
  std::mt19937_64 rng(seed ^ 0x73746172ULL);
  task.reset(seed, observation);
  random_start(task, plane, o, rng);
  task.observe(observation);
  pilot.reset(seed);

  DemoEpisode e{episode, plane, {}, {}, {}};
  const auto steps = static_cast<std::int64_t>(std::llround(seconds / spec.control_period_s));
  auto next_tick = std::chrono::steady_clock::now();
  for (std::int64_t k = 0; k < steps; ++k) {
    pilot.act(observation, action);
    e.time_s.push_back(static_cast<double>(k) * spec.control_period_s);
    e.samples.push_back({static_cast<float>(observation[0]), static_cast<float>(observation[1]),
                         static_cast<float>(observation[sim::kDroneAltitude]), static_cast<float>(action[0]),
                         static_cast<float>(action[1]), static_cast<float>(action[3])});
    e.yaw_rate.push_back(static_cast<float>(action[2]));
    const sim::StepResult r = task.step(action, observation);
    if (r.terminated) break;  // a crash ends the episode; what led to it stays recorded
    if (o.real_time) {
      next_tick +=
          std::chrono::duration_cast<std::chrono::steady_clock::duration>(std::chrono::duration<double>(spec.control_period_s));
      std::this_thread::sleep_until(next_tick);
    }
  }
  return e;
}

}  // namespace

DemoPlanes parse_demo_planes(const std::string& name) {
  if (name == "separate") return DemoPlanes::kSeparate;
  if (name == "xy") return DemoPlanes::kXy;
  if (name == "z") return DemoPlanes::kZ;
  if (name == "both") return DemoPlanes::kBoth;
  throw std::invalid_argument("unknown planes '" + name + "' (expected separate, xy, z or both)");
}

void RecordOptions::validate() const {
  if (!(seconds > 0 && seconds <= 1e6)) throw std::invalid_argument("demo: seconds must be in (0, 10^6]");
  if (!(episode_s > 0 && episode_s <= seconds)) throw std::invalid_argument("demo: episode seconds must be in (0, seconds]");
  if (!(start_radius_m >= 0 && start_radius_m <= 2.0))
    throw std::invalid_argument("demo: start radius must be in [0, 2] m (inside the square)");
  if (!(start_altitude_m >= 0 && start_altitude_m <= 3.0))
    throw std::invalid_argument("demo: start altitude offset must be in [0, 3] m");
}

std::vector<DemoEpisode> record_demonstration(const sim::TaskConfig& config, const PilotFor& pilot, const RecordOptions& o,
                                              const EpisodeDone& done) {
  o.validate();
  if (config.kind != sim::TaskKind::kHover || config.command != sim::CommandInterface::kDrone)
    throw std::invalid_argument("demo: demonstrations are flown on the hover task through the AR.Drone command interface");
  sim::QuadTask task(config);
  std::vector<DemoEpisode> out;
  double flown_s = 0;
  for (int k = 0; o.seconds - flown_s > 1e-9; ++k) {
    const double seconds = std::min(o.episode_s, o.seconds - flown_s);
    const Planes plane = episode_plane(o.planes, k);
    out.push_back(fly_episode(task, pilot(plane), plane, k, seconds, o));
    flown_s += seconds;
    if (done) done(out.back(), flown_s);
  }
  return out;
}

}  // namespace quadcrl::workers
