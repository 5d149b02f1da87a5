#include "workers/demos/warm_start.hpp"

#include <chrono>
#include <cmath>
#include <fstream>
#include <iterator>
#include <memory>
#include <sstream>
#include <stdexcept>

#include "core/clock.hpp"
#include "policy/io/binary_io.hpp"
#include "policy/soiam/memory_file.hpp"
#include "sim/env_factory.hpp"
#include "workers/demos/demo_recorder.hpp"
#include "workers/demos/soiam_controller.hpp"

namespace quadcrl::workers {

namespace {

using policy::soiam::Planes;
using policy::soiam::Sample;

constexpr int kHoverObservations = 8, kHoverActions = 2;
constexpr int kMinEpisodeSamples = 3;  // central differences need a neighbour on each side
constexpr double kReplayArea_m = 1e3;  // the replay only reads the attitude: it never leaves

// The project's binary files (memories, checkpoints) begin with "QCRL"; a CSV does not.
bool is_binary_file(const std::string& head) { return head.starts_with("QCRL"); }

std::string file_head(const std::filesystem::path& path, std::size_t bytes) {
  std::ifstream in(path, std::ios::binary);
  if (!in || !std::filesystem::is_regular_file(path)) throw std::runtime_error("cannot read demonstrations " + path.string());
  std::string head(bytes, '\0');
  in.read(head.data(), static_cast<std::streamsize>(bytes));
  head.resize(static_cast<std::size_t>(in.gcount()));
  return head;
}

// A memory's demonstration: what it flies by recall, XY episodes from random starts.
std::vector<DemoEpisode> fly_memory(const std::filesystem::path& path, std::uint64_t seed) {
  policy::soiam::DataPool pool(policy::soiam::PoolConfig{}, policy::soiam::load_memory_file(path));
  LocalSoiamMemory memory(pool);
  SoiamController controller(memory);
  RecordOptions options;
  options.seconds = kMemoryFlightSeconds;
  options.planes = DemoPlanes::kXy;
  options.seed = seed;
  sim::TaskConfig flight;
  flight.command = sim::CommandInterface::kDrone;
  flight.episode_s = options.episode_s;
  return record_demonstration(
      flight, [&](Planes) -> sim::Controller& { return controller; }, options);
}

// The hover task that replays commands to read the attitude they give: the drone interface,
// no disturbance, no initial noise, a square it cannot leave.
sim::QuadTask replay_task(const sim::EnvOptions& env, std::size_t samples) {
  sim::TaskConfig c = sim::quad_task_config("hover", env);
  c.command = sim::CommandInterface::kDrone;
  c.disturbance = {};
  c.sensing = {};
  c.initial_noise = {0, 0, 0, 0, 0};
  c.area_half_width_m = kReplayArea_m;
  c.episode_s = static_cast<double>(samples + 1) / c.control_rate_hz;
  return sim::QuadTask(c);
}

// Roll, pitch and their rates (rows 2, 3, 6, 7 of the hover observation) through the episode.
void replay_attitude(const DemoEpisode& e, const sim::EnvOptions& env, Eigen::MatrixXd& o) {
  sim::QuadTask task = replay_task(env, e.samples.size());
  std::vector<double> observation(sim::kDroneObservationSize), command(4);
  task.reset(0, observation);
  for (std::size_t k = 0; k < e.samples.size(); ++k) {
    for (const int row : {2, 3, 6, 7}) o(row, static_cast<Eigen::Index>(k)) = observation[row];
    // The altitude is not the hover task's: the vertical command is left out.
    command = {e.samples[k].roll, e.samples[k].pitch, e.yaw_rate[k], 0.0};
    task.step(command, observation);
  }
}

// The acceleration with the drone command's attitude set-point (flight_controller.cpp), in the
// task's normalised units, into column k of `actions`.
void normalized_acceleration(const Sample& s, const sim::TaskConfig& task, const sim::EnvSpec& spec, Eigen::MatrixXd& actions,
                             Eigen::Index k) {
  const double g = task.quad.gravity_mps2, tilt = task.controller.drone_max_tilt_rad;
  const double pitch = s.pitch * tilt, roll = s.roll * tilt;
  const double a[kHoverActions] = {-g * std::tan(pitch), g * std::tan(roll) / std::cos(pitch)};
  for (int j = 0; j < kHoverActions; ++j)
    actions(j, k) = 2.0 * (a[j] - spec.action_low[j]) / (spec.action_high[j] - spec.action_low[j]) - 1.0;
}

// The hover task's reward (quad_task.cpp) of arriving at observation column k.
double hover_reward(const Eigen::MatrixXd& o, Eigen::Index k) {
  return -(o(0, k) * o(0, k) + o(1, k) * o(1, k) + 0.01 * (o(4, k) * o(4, k) + o(5, k) * o(5, k)));
}

DemoTransitions transitions_of(const DemoEpisode& e, const sim::EnvOptions& env, const sim::TaskConfig& task,
                               const sim::EnvSpec& spec) {
  const auto n = static_cast<Eigen::Index>(e.samples.size());
  DemoTransitions t{Eigen::MatrixXd::Zero(kHoverObservations, n), Eigen::MatrixXd(kHoverActions, n), std::vector<double>(n)};
  for (Eigen::Index k = 0; k < n; ++k) {
    t.observations(0, k) = e.samples[k].ex;
    t.observations(1, k) = e.samples[k].ey;
    normalized_acceleration(e.samples[k], task, spec, t.actions, k);
  }
  for (Eigen::Index k = 0; k < n; ++k) {  // central differences, one-sided at the ends
    const Eigen::Index before = std::max<Eigen::Index>(k - 1, 0), after = std::min(k + 1, n - 1);
    const double dt = (e.time_s[after] - e.time_s[before]);
    t.observations.block<2, 1>(4, k) = (t.observations.block<2, 1>(0, after) - t.observations.block<2, 1>(0, before)) / dt;
  }
  replay_attitude(e, env, t.observations);
  for (Eigen::Index k = 0; k < n; ++k) t.rewards[k] = hover_reward(t.observations, std::min(k + 1, n - 1));
  return t;
}

void check_hover_task(const std::string& task, const sim::EnvSpec& spec, const std::filesystem::path& path) {
  if (task == "hover" && spec.observation_size == kHoverObservations && spec.action_size == kHoverActions) return;
  std::ostringstream message;
  message << path.string() << " holds demonstrations of the hover task (" << kHoverObservations << " observations, "
          << kHoverActions << " actions); task '" << task << "' has " << spec.observation_size << " observations and "
          << spec.action_size << " actions";
  throw std::invalid_argument(message.str());
}

}  // namespace

LoadedDemonstrations load_warm_start_episodes(const std::filesystem::path& path, std::uint64_t seed) {
  if (!is_binary_file(file_head(path, policy::kFrameHeaderBytes))) return {load_demonstration(path), false};
  try {
    return {fly_memory(path, seed), true};
  } catch (const std::runtime_error& e) {
    const std::string what = e.what();
    throw std::runtime_error(what.find(path.string()) == std::string::npos ? path.string() + ": " + what : what);
  }
}

std::vector<DemoTransitions> hover_transitions(const std::vector<DemoEpisode>& episodes, const sim::EnvOptions& env) {
  const sim::TaskConfig task = sim::quad_task_config("hover", env);
  const sim::QuadTask hover(task);
  std::vector<DemoTransitions> out;
  for (const DemoEpisode& e : episodes)
    if (e.plane != Planes::kZ && e.samples.size() >= kMinEpisodeSamples)
      out.push_back(transitions_of(e, env, task, hover.spec()));
  return out;
}

policy::DemonstrationBatch cloning_batch(std::span<const DemoTransitions> demos,
                                         const policy::ObservationNormalizer& normalizer) {
  policy::DemonstrationBatch b;
  b.batch = static_cast<int>(demos.size());
  for (const DemoTransitions& d : demos) b.steps = std::max(b.steps, static_cast<int>(d.observations.cols()));
  const auto n = static_cast<Eigen::Index>(b.steps) * b.batch;
  b.observations = policy::Matrix<float>::Zero(kHoverObservations, n);
  b.actions = policy::Matrix<float>::Zero(kHoverActions, n);
  b.continues.assign(n, 1.0f);
  b.weights.assign(n, 0.0f);
  for (int e = 0; e < b.batch; ++e) {
    const DemoTransitions& d = demos[e];
    b.continues[e] = 0.0f;
    for (Eigen::Index t = 0; t < d.observations.cols(); ++t) {
      const Eigen::Index column = t * b.batch + e;
      normalizer.normalize({d.observations.col(t).data(), kHoverObservations},
                           {b.observations.col(column).data(), kHoverObservations});
      b.actions.col(column) = d.actions.col(t).cast<float>();
      b.weights[column] = 1.0f;
    }
  }
  return b;
}

policy::ValueBatch value_batch(const policy::DemonstrationBatch& cloning, std::span<const DemoTransitions> demos, double gamma,
                               double reward_scale) {
  policy::ValueBatch v{cloning.observations,
                       cloning.steps,
                       cloning.batch,
                       cloning.continues,
                       cloning.weights,
                       std::vector<float>(cloning.weights.size(), 0.0f),
                       {}};
  for (int e = 0; e < cloning.batch; ++e) {
    const std::vector<double>& r = demos[e].rewards;
    // The return after the last step: its reward going on (γ = 1: for 10^6 steps).
    double future = reward_scale * r.back() / (1.0 - std::min(gamma, 1.0 - 1e-6));
    for (std::size_t t = r.size(); t-- > 0;) {
      future = reward_scale * r[t] + gamma * future;
      v.targets[t * cloning.batch + e] = static_cast<float>(future);
    }
  }
  return v;
}

std::string WarmStartReport::summary() const {
  std::ostringstream s;
  s << "warm start: " << episodes << " demonstration episodes, " << samples << " samples";
  if (flown_steps > 0) s << " (" << flown_steps << " steps of recall flight)";
  s << "; mean-action error " << cloning.loss_before << " -> " << cloning.loss_after << ", value loss " << value.loss_before
    << " -> " << value.loss_after << "; " << seconds << " s";
  return s.str();
}

namespace {

// The demonstrations, read (or flown), as the hover task's transitions.
std::vector<DemoTransitions> task_demonstrations(const TrainerConfig& config, const std::filesystem::path& path,
                                                 WarmStartReport& r) {
  LoadedDemonstrations loaded;
  try {
    loaded = load_warm_start_episodes(path, config.seed);
  } catch (const std::runtime_error& e) {
    throw std::invalid_argument(e.what());
  }
  std::vector<DemoTransitions> demos = hover_transitions(loaded.episodes, config.env);
  if (demos.empty()) throw std::invalid_argument(path.string() + " holds no XY demonstration episode of 3 samples or more");
  r.episodes = static_cast<int>(demos.size());
  for (const DemoTransitions& d : demos) r.samples += d.observations.cols();
  if (loaded.recalled)
    for (const DemoEpisode& e : loaded.episodes) r.flown_steps += static_cast<std::int64_t>(e.samples.size());
  return demos;
}

void merge_observations(std::span<const DemoTransitions> demos, policy::ObservationNormalizer& normalizer) {
  Eigen::MatrixXd all(kHoverObservations, 0);
  for (const DemoTransitions& d : demos) {
    all.conservativeResize(Eigen::NoChange, all.cols() + d.observations.cols());
    all.rightCols(d.observations.cols()) = d.observations;
  }
  normalizer.update(all);
}

}  // namespace

policy::Checkpoint warm_start_checkpoint(const TrainerConfig& config, const std::filesystem::path& path,
                                         WarmStartReport* report) {
  const auto start = std::chrono::steady_clock::now();
  check_hover_task(config.task, sim::make_env(config.task, config.env)->spec(), path);
  WarmStartReport r;
  const std::vector<DemoTransitions> demos = task_demonstrations(config, path, r);
  policy::Checkpoint c = SerialTrainer(config).checkpoint();  // the fresh run's θ and φ
  if (config.normalize_observations) merge_observations(demos, c.normalizer);
  const policy::GaussianPolicy<float> policy(c.policy);
  const policy::ValueFunction value(c.value);
  const policy::DemonstrationBatch batch = cloning_batch(demos, c.normalizer);
  r.cloning = policy::clone_mean_action(policy, c.theta, batch, {.bptt_truncation = config.trpo.bptt_truncation});
  r.value = value.fit(c.phi, value_batch(batch, demos, config.gae.gamma, config.reward_scale), config.value_fit);
  r.seconds = seconds_since(start);
  c.counters.env_steps = r.flown_steps;
  c.counters.wall_s = r.seconds;
  if (report) *report = r;
  return c;
}

void check_warm_start_head(const std::string& head, const std::string& task) {
  if (task != "hover") throw std::runtime_error("demonstrations are of the hover task, not '" + task + "'");
  if (is_binary_file(head)) return policy::soiam::check_memory_file_head(head);
  const std::string header = demonstration_csv_header();
  const std::string windows_header = header.substr(0, header.size() - 1) + "\r\n";
  if (!head.starts_with(header) && !head.starts_with(windows_header))
    throw std::runtime_error("neither a SOIAM memory file nor a demonstration CSV (its first line must be '" +
                             header.substr(0, header.size() - 1) + "')");
}

}  // namespace quadcrl::workers
