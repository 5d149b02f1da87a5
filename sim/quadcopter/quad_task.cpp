#include "sim/quadcopter/quad_task.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "sim/quadcopter/cvode_quad.hpp"

namespace quadcrl::sim {

namespace {

constexpr double kHoverTerminalReward = -1000.0;
constexpr double kPoleTerminalReward = -2000.0;
constexpr double kPoleSurvivalBonus = 20.0;

void require(bool ok, const char* what) {
  if (!ok) throw std::invalid_argument(std::string("TaskConfig.") + what);
}

bool finite_nonnegative(double v) { return std::isfinite(v) && v >= 0.0; }

EnvSpec make_spec(const TaskConfig& c) {
  EnvSpec spec;
  spec.name = task_name(c.kind);
  const bool drone = c.command == CommandInterface::kDrone;
  spec.observation_size = (c.kind == TaskKind::kHover ? 8 : 12) + (drone ? 3 : 0);
  if (drone) {
    spec.action_size = 4;
    spec.action_low = {-1.0, -1.0, -1.0, -1.0};
    spec.action_high = {1.0, 1.0, 1.0, 1.0};
  } else {
    spec.action_size = 2;
    const double a_max = max_task_acceleration_mps2(c.quad);
    spec.action_low = {-a_max, -a_max};
    spec.action_high = {a_max, a_max};
  }
  spec.control_period_s = 1.0 / c.control_rate_hz;
  spec.max_episode_steps = std::llround(c.episode_s * c.control_rate_hz);
  return spec;
}

std::unique_ptr<QuadPhysics> make_physics(const TaskConfig& c) {
  if (c.physics == PhysicsBackend::kCvode) return std::make_unique<CvodeQuad>(c.quad);
  const PoleMount mount = c.kind == TaskKind::kHover  ? PoleMount::kNone
                          : c.kind == TaskKind::kPole ? PoleMount::kJoint
                                                      : PoleMount::kFree;
  return std::make_unique<OdeQuad>(c.quad, mount, c.pole);
}

// The pole's weight is fed forward so altitude holds without waiting for the integrator.
FlightControllerConfig controller_config(const TaskConfig& c) {
  FlightControllerConfig fc = c.controller;
  if (c.kind != TaskKind::kHover) fc.payload_kg += c.pole.mass_kg;
  return fc;
}

}  // namespace

TaskKind parse_task_kind(const std::string& name) {
  if (name == "hover") return TaskKind::kHover;
  if (name == "pole") return TaskKind::kPole;
  if (name == "pole-free") return TaskKind::kPoleFree;
  throw std::invalid_argument("unknown task '" + name + "' (expected hover, pole or pole-free)");
}

PhysicsBackend parse_physics_backend(const std::string& name) {
  if (name == "ode") return PhysicsBackend::kOde;
  if (name == "cvode") return PhysicsBackend::kCvode;
  throw std::invalid_argument("unknown physics backend '" + name + "' (expected ode or cvode)");
}

std::string task_name(TaskKind kind) {
  switch (kind) {
    case TaskKind::kHover:
      return "hover";
    case TaskKind::kPole:
      return "pole";
    case TaskKind::kPoleFree:
      return "pole-free";
  }
  return "unknown";
}

int TaskConfig::substeps_per_step() const { return static_cast<int>(std::lround(physics_rate_hz / control_rate_hz)); }

void TaskConfig::validate() const {
  require(std::isfinite(physics_rate_hz) && physics_rate_hz > 0.0, "physics_rate_hz must be finite and > 0");
  require(std::isfinite(control_rate_hz) && control_rate_hz > 0.0 && control_rate_hz <= physics_rate_hz,
          "control_rate_hz must be finite, > 0 and <= physics_rate_hz");
  require(std::abs(physics_rate_hz / control_rate_hz - substeps_per_step()) < 1e-9,
          "physics_rate_hz must be a whole multiple of control_rate_hz");
  require(std::isfinite(episode_s) && episode_s * control_rate_hz >= 1.0,
          "episode_s must be finite and last at least one control step");
  require(std::isfinite(target_x_m) && std::isfinite(target_y_m), "target must be finite");
  require(std::isfinite(start_x_m) && std::isfinite(start_y_m), "start must be finite");
  require(std::isfinite(area_half_width_m) && area_half_width_m > 0.0, "area_half_width_m must be finite and > 0");
  require(finite_nonnegative(crash_altitude_m), "crash_altitude_m must be finite and >= 0");
  require(max_tilt_rad > 0.0 && max_tilt_rad <= std::numbers::pi, "max_tilt_rad must be in (0, π]");
  require(std::isfinite(pole_min_top_height_m), "pole_min_top_height_m must be finite");
  const SensingConfig& e = sensing;
  require(finite_nonnegative(e.position_sigma_m) && finite_nonnegative(e.velocity_sigma_mps) &&
              finite_nonnegative(e.position_smoothing_s) && std::isfinite(e.position_time_constant_s) &&
              e.position_time_constant_s > 0.0,
          "sensing: sigmas must be finite and >= 0, the time constant > 0");
  require(finite_nonnegative(e.latency_s) && e.latency_s <= 2.0, "sensing.latency_s must be in [0, 2]");
  const InitialNoise& n = initial_noise;
  require(finite_nonnegative(n.position_m) && finite_nonnegative(n.velocity_mps) && finite_nonnegative(n.attitude_rad) &&
              finite_nonnegative(n.body_rate_radps) && finite_nonnegative(n.pole_tilt_rad),
          "initial_noise entries must be finite and >= 0");
  require(kind == TaskKind::kHover || physics == PhysicsBackend::kOde,
          "physics: the CVODE reference model has no pole; use ode for pole tasks");
  quad.validate();
  controller.validate();
  disturbance.validate();
  if (kind != TaskKind::kHover) pole.validate();
}

QuadTask::QuadTask(const TaskConfig& config)
    : config_((config.validate(), config)),
      spec_(make_spec(config)),
      physics_(make_physics(config)),
      ode_(dynamic_cast<OdeQuad*>(physics_.get())),
      controller_(config.quad, controller_config(config)),
      disturbance_(config.disturbance),
      physics_dt_s_(1.0 / config.physics_rate_hz),
      target_{config.target_x_m, config.target_y_m, config.controller.target_altitude_m},
      latency_steps_(static_cast<int>(std::lround(config.sensing.latency_s * config.control_rate_hz))),
      estimates_(static_cast<std::size_t>(latency_steps_ + 1) * spec_.observation_size) {}

void QuadTask::set_target(double x_m, double y_m, double altitude_m) {
  if (!std::isfinite(x_m) || !std::isfinite(y_m) || !std::isfinite(altitude_m) || altitude_m <= 0.0)
    throw std::invalid_argument("QuadTask::set_target: the target must be finite and above the ground");
  target_ = {x_m, y_m, altitude_m};
  controller_.set_target_altitude(altitude_m);
}

void QuadTask::reset(std::uint64_t seed, std::span<double> observation) {
  if (static_cast<int>(observation.size()) != spec_.observation_size)
    throw std::invalid_argument(spec_.name + ": observation buffer has the wrong size");
  // Separate streams for the initial state and the disturbances, both from the seed.
  reset_rng_.seed(seed);
  disturbance_.reset(seed ^ 0x9e3779b97f4a7c15ULL);
  std::normal_distribution<double> normal(0.0, 1.0);
  const InitialNoise& n = config_.initial_noise;
  auto noise = [&](double sigma) { return sigma * normal(reset_rng_); };

  QuadState s;
  s.position_m = {config_.start_x_m + noise(n.position_m), config_.start_y_m + noise(n.position_m),
                  -config_.controller.target_altitude_m + noise(n.position_m)};
  s.velocity_mps = {noise(n.velocity_mps), noise(n.velocity_mps), noise(n.velocity_mps)};
  s.attitude = quaternion_from_euler({noise(n.attitude_rad), noise(n.attitude_rad), config_.controller.heading_rad});
  s.body_rate_radps = {noise(n.body_rate_radps), noise(n.body_rate_radps), noise(n.body_rate_radps)};
  s.rotor_speed_radps.fill(config_.quad.hover_rotor_speed_radps());
  const double tilt_x = noise(n.pole_tilt_rad), tilt_y = noise(n.pole_tilt_rad);
  if (ode_)
    ode_->reset(s, tilt_x, tilt_y);
  else
    physics_->reset(s);

  controller_.reset();
  target_ = {config_.target_x_m, config_.target_y_m, config_.controller.target_altitude_m};
  elapsed_steps_ = 0;
  episode_diverged_ = false;
  sensing_rng_.seed(seed ^ 0x73656e7365ULL);
  for (int k = 0; k < 3; ++k) wander_m_[k] = config_.sensing.position_sigma_m * normal(sensing_rng_);
  position_error_m_ = wander_m_;
  estimates_taken_ = 0;
  write_observation(observation);
  sense(observation, true);
}

StepResult QuadTask::step(std::span<const double> action, std::span<double> observation) {
  check_step_arguments(spec_, action, observation);
  auto clipped = [&](int i) { return std::clamp(action[i], spec_.action_low[i], spec_.action_high[i]); };
  const bool drone = config_.command == CommandInterface::kDrone;
  const AccelCommand accel{clipped(0), clipped(1)};
  const DroneCommand drone_command = drone ? DroneCommand{clipped(0), clipped(1), clipped(2), clipped(3)} : DroneCommand{};
  for (int k = 0; k < config_.substeps_per_step() && !episode_diverged_; ++k) {
    RotorSpeeds motors = drone ? controller_.motor_commands(physics_->state(), drone_command, physics_dt_s_)
                               : controller_.motor_commands(physics_->state(), accel, physics_dt_s_);
    disturbance_.perturb(motors);
    physics_->step(motors, disturbance_.next_force(physics_dt_s_), physics_dt_s_);
    const QuadState& s = physics_->state();
    if (!s.position_m.allFinite() || !s.velocity_mps.allFinite() || !s.attitude.coeffs().allFinite() ||
        !s.body_rate_radps.allFinite()) {
      episode_diverged_ = true;
      ++diverged_episodes_;
    }
  }
  ++elapsed_steps_;
  StepResult result;
  result.info = classify();
  result.terminated = result.info.left_area || result.info.crashed || result.info.diverged || result.info.pole_fell;
  result.truncated = !result.terminated && elapsed_steps_ >= spec_.max_episode_steps;
  result.reward = reward(result.terminated);
  write_observation(observation);
  sense(observation, true);
  return result;
}

StepInfo QuadTask::classify() const {
  const QuadState& s = physics_->state();
  StepInfo info;
  info.elapsed_steps = elapsed_steps_;
  info.time_s = elapsed_steps_ * spec_.control_period_s;
  info.diverged = episode_diverged_;
  if (episode_diverged_) return info;
  const double dx = s.position_m.x() - target_.x_m, dy = s.position_m.y() - target_.y_m;
  info.left_area = std::abs(dx) > config_.area_half_width_m || std::abs(dy) > config_.area_half_width_m;
  // Tilt: angle between body z and world z.
  const double cos_tilt = (s.attitude * Eigen::Vector3d::UnitZ()).z();
  info.crashed = -s.position_m.z() < config_.crash_altitude_m || cos_tilt < std::cos(config_.max_tilt_rad);
  if (ode_ && ode_->has_pole()) info.pole_fell = s.position_m.z() - ode_->pole_state().top_m.z() < config_.pole_min_top_height_m;
  return info;
}

double QuadTask::reward(bool terminal) const {
  const bool hover = config_.kind == TaskKind::kHover;
  if (terminal) return hover ? kHoverTerminalReward : kPoleTerminalReward;
  const QuadState& s = physics_->state();
  const double speed2 = s.velocity_mps.head<2>().squaredNorm();
  if (hover) {
    const double dx = s.position_m.x() - target_.x_m, dy = s.position_m.y() - target_.y_m;
    return -(dx * dx + dy * dy + 0.01 * speed2);
  }
  const Eigen::Vector2d p = (ode_->pole_state().com_m - s.position_m).head<2>();
  return kPoleSurvivalBonus - (0.01 * p.squaredNorm() + 0.005 * speed2);
}

void QuadTask::observe(std::span<double> observation) {
  if (static_cast<int>(observation.size()) != spec_.observation_size)
    throw std::invalid_argument(spec_.name + ": observation buffer has the wrong size");
  write_observation(observation);
  sense(observation, false);
}

void QuadTask::sense(std::span<double> o, bool advance) {
  const SensingConfig& c = config_.sensing;
  if (!c.enabled()) return;
  const bool drone = config_.command == CommandInterface::kDrone;
  const std::size_t altitude = drone ? o.size() - 3 : 0;  // drone interface: altitude, climb rate
  const std::size_t n = o.size(), slots = static_cast<std::size_t>(latency_steps_) + 1;
  if (advance) {
    std::normal_distribution<double> normal(0.0, 1.0);
    if (estimates_taken_ > 0) {  // the OU error moves on by one control period, exactly
      const double decay = std::exp(-spec_.control_period_s / c.position_time_constant_s);
      const double smooth = 1 - std::exp(-spec_.control_period_s / c.position_smoothing_s);
      for (int k = 0; k < 3; ++k) {
        wander_m_[k] = decay * wander_m_[k] + c.position_sigma_m * std::sqrt(1 - decay * decay) * normal(sensing_rng_);
        position_error_m_[k] += smooth * (wander_m_[k] - position_error_m_[k]);
      }
    }
    double* e = &estimates_[(static_cast<std::size_t>(estimates_taken_) % slots) * n];
    std::copy(o.begin(), o.end(), e);
    e[0] += position_error_m_.x() + target_.x_m;
    e[1] += position_error_m_.y() + target_.y_m;
    e[4] += c.velocity_sigma_mps * normal(sensing_rng_);
    e[5] += c.velocity_sigma_mps * normal(sensing_rng_);
    if (drone) {
      e[altitude] += position_error_m_.z() + target_.altitude_m;
      e[altitude + 1] += c.velocity_sigma_mps * normal(sensing_rng_);
    }
    // Before the latency has passed, the first estimate is all there is.
    if (estimates_taken_ == 0)
      for (std::size_t slot = 1; slot < slots; ++slot) std::copy(e, e + n, &estimates_[slot * n]);
    ++estimates_taken_;
  }
  // The oldest estimate in the ring is the one the latency lets through.
  const double* old = &estimates_[(static_cast<std::size_t>(estimates_taken_) % slots) * n];
  std::copy(old, old + n, o.begin());
  o[0] -= target_.x_m;
  o[1] -= target_.y_m;
  if (drone) o[altitude] -= target_.altitude_m;
}

void QuadTask::write_observation(std::span<double> o) const {
  const QuadState& s = physics_->state();
  const EulerAngles e = euler_from_rotation(s.attitude.toRotationMatrix());
  const Eigen::Vector3d euler_rates = euler_rates_from_body_rates(e, s.body_rate_radps);
  o[0] = s.position_m.x() - target_.x_m;
  o[1] = s.position_m.y() - target_.y_m;
  o[2] = e.roll_rad;
  o[3] = e.pitch_rad;
  o[4] = s.velocity_mps.x();
  o[5] = s.velocity_mps.y();
  o[6] = euler_rates.x();
  o[7] = euler_rates.y();
  std::size_t next = 8;
  if (config_.kind != TaskKind::kHover) {
    const PoleState p = ode_->pole_state();
    o[8] = p.com_m.x() - s.position_m.x();
    o[9] = p.com_m.y() - s.position_m.y();
    o[10] = p.com_velocity_mps.x() - s.velocity_mps.x();
    o[11] = p.com_velocity_mps.y() - s.velocity_mps.y();
    next = 12;
  }
  if (config_.command != CommandInterface::kDrone) return;
  o[next] = -s.position_m.z() - target_.altitude_m;
  o[next + 1] = -s.velocity_mps.z();
  o[next + 2] = wrap_angle(e.yaw_rad - config_.controller.heading_rad);
}

std::optional<PoleState> QuadTask::pole_state() const {
  if (!ode_ || !ode_->has_pole()) return std::nullopt;
  return ode_->pole_state();
}

}  // namespace quadcrl::sim
