#include "sim/mujoco/mujoco_env.hpp"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <map>
#include <numbers>
#include <stdexcept>
#include <system_error>
#include <vector>

namespace quadcrl::sim {

namespace {

struct TaskTraits {
  const char* name;
  const char* model_file;  // ours, in the model folder; empty: found elsewhere
  int frame_skip;
  std::int64_t default_episode_steps;
};

const TaskTraits& traits(MujocoTask t) {
  static const TaskTraits kPendulum{"mujoco:inverted-pendulum", "inverted_pendulum.xml", 2, 1000};
  static const TaskTraits kReacher{"mujoco:reacher", "reacher.xml", 2, 50};
  static const TaskTraits kHumanoid{"mujoco:humanoid", "", 3, 1000};
  return t == MujocoTask::kInvertedPendulum ? kPendulum : t == MujocoTask::kReacher ? kReacher : kHumanoid;
}

constexpr double kPendulumMaxAngle_rad = 0.2;
constexpr double kPendulumResetNoise = 0.01;
constexpr double kReacherTargetRadius_m = 0.2;
constexpr double kHumanoidMinHeight_m = 1.0, kHumanoidMaxHeight_m = 2.0;
constexpr double kHumanoidResetNoise = 0.01;

[[noreturn]] void mismatch(const std::filesystem::path& file, const std::string& task, const std::string& what) {
  throw std::runtime_error(file.string() + " does not fit " + task + ": " + what);
}

int body_named(const mjModel* m, const char* name, const std::filesystem::path& file, const std::string& task) {
  const int id = mj_name2id(m, mjOBJ_BODY, name);
  if (id < 0) mismatch(file, task, std::string("no body named '") + name + "'");
  return id;
}

// Joints and actuators the task's code relies on.
void check_fits(const mjModel* m, MujocoTask t, const std::filesystem::path& file) {
  const std::string task = traits(t).name;
  auto require = [&](bool ok, const std::string& what) {
    if (!ok) mismatch(file, task, what);
  };
  switch (t) {
    case MujocoTask::kInvertedPendulum:
      require(m->nq == 2 && m->nv == 2 && m->nu == 1, "needs 2 joints (slide, hinge) and 1 actuator");
      require(m->jnt_type[0] == mjJNT_SLIDE && m->jnt_type[1] == mjJNT_HINGE, "joint 0 must slide and joint 1 be a hinge");
      break;
    case MujocoTask::kReacher:
      require(m->nq == 4 && m->nv == 4 && m->nu == 2, "needs 2 arm hinges, 2 target slides and 2 actuators");
      body_named(m, "fingertip", file, task);
      body_named(m, "target", file, task);
      break;
    case MujocoTask::kHumanoid:
      require(m->njnt > 1 && m->jnt_type[0] == mjJNT_FREE, "joint 0 must be the free root joint");
      require(m->nu >= 1, "needs actuators");
      body_named(m, "torso", file, task);
      break;
  }
}

int observation_size(const mjModel* m, MujocoTask t) {
  switch (t) {
    case MujocoTask::kInvertedPendulum:
      return 4;
    case MujocoTask::kReacher:
      return 11;
    case MujocoTask::kHumanoid:
      return (m->nq - 2) + m->nv + 10 * m->nbody + 6 * m->nbody + m->nv + 6 * m->nbody;
  }
  return 0;
}

EnvSpec make_spec(const mjModel* m, const MujocoConfig& c) {
  const TaskTraits& tr = traits(c.task);
  EnvSpec s;
  s.name = tr.name;
  s.observation_size = observation_size(m, c.task);
  s.action_size = m->nu;
  for (int i = 0; i < m->nu; ++i) {
    const bool limited = m->actuator_ctrllimited[i];
    s.action_low.push_back(limited ? m->actuator_ctrlrange[2 * i] : -1.0);
    s.action_high.push_back(limited ? m->actuator_ctrlrange[2 * i + 1] : 1.0);
  }
  s.control_period_s = m->opt.timestep * tr.frame_skip;
  s.max_episode_steps = c.max_episode_steps > 0 ? c.max_episode_steps : tr.default_episode_steps;
  return s;
}

// The nearest share/quadcrl/mujoco above the running program: PREFIX/bin/quadcrld finds
// PREFIX/share/quadcrl/mujoco wherever the tree was installed or moved, and a build tree holds
// a copy (build/release/share/quadcrl/mujoco, for its bin/ and test/ programs), so that it
// never flies an older installation's models nor needs the source tree. Empty if none.
std::filesystem::path model_folder_above_program() {
  std::error_code error;
  const auto program = std::filesystem::read_symlink("/proc/self/exe", error);
  if (error) return {};
  for (auto dir = program.parent_path(); dir.has_relative_path(); dir = dir.parent_path()) {
    const auto folder = dir.parent_path() / QUADCRL_MODEL_SUBDIR;
    if (std::filesystem::is_directory(folder, error)) return folder;
  }
  return {};
}

// QUADCRL_MODEL_DIR, then the folder beside the program, then the configured installation.
std::filesystem::path model_folder() {
  if (const char* dir = std::getenv("QUADCRL_MODEL_DIR")) return dir;
  if (auto folder = model_folder_above_program(); !folder.empty()) return folder;
  return QUADCRL_INSTALLED_MODEL_DIR;
}

}  // namespace

bool mujoco_built() { return true; }

std::unique_ptr<Env> make_mujoco_env(const MujocoConfig& config) { return std::make_unique<MujocoEnv>(config); }

std::filesystem::path default_mujoco_model(MujocoTask task) {
  if (task != MujocoTask::kHumanoid) {
    const auto path = model_folder() / traits(task).model_file;
    if (!std::filesystem::exists(path)) throw std::runtime_error("the model file " + path.string() + " is missing");
    return path;
  }
  for (const char* p : {"/usr/share/mujoco/model/humanoid/humanoid.xml", "/usr/local/share/mujoco/model/humanoid/humanoid.xml"})
    if (std::filesystem::exists(p)) return p;
  throw std::runtime_error(
      "mujoco:humanoid needs MuJoCo's humanoid model (model/humanoid/humanoid.xml under share/mujoco): "
      "apt-get install libmujoco-samples, or give --model FILE");
}

std::shared_ptr<const MujocoModel> MujocoModel::load(const std::filesystem::path& xml) {
  static std::map<std::filesystem::path, std::shared_ptr<const MujocoModel>> loaded;  // one per file and process
  const auto absolute = std::filesystem::absolute(xml);
  if (const auto it = loaded.find(absolute); it != loaded.end()) return it->second;
  if (!std::filesystem::exists(absolute)) throw std::runtime_error("the model file " + absolute.string() + " does not exist");
  char error[1000] = "";
  mjModel* m = mj_loadXML(absolute.c_str(), nullptr, error, sizeof error);
  if (!m) throw std::runtime_error("MuJoCo cannot load " + absolute.string() + ": " + error);
  auto model = std::make_shared<const MujocoModel>(m);
  loaded.emplace(absolute, model);
  return model;
}

MujocoEnv::MujocoEnv(const MujocoConfig& config)
    : config_(config),
      model_path_(config.model.empty() ? default_mujoco_model(config.task) : config.model),
      model_(MujocoModel::load(model_path_)),
      spec_((check_fits(model_->get(), config.task, model_path_), make_spec(model_->get(), config))),
      frame_skip_(traits(config.task).frame_skip),
      data_(mj_makeData(model_->get())) {
  if (config.max_episode_steps < 0) throw std::invalid_argument("mujoco: the episode limit must be >= 0 (0: the task's)");
  if (!data_) throw std::runtime_error("MuJoCo could not allocate the data of " + spec_.name);
  const mjModel* m = model_->get();
  if (config.task == MujocoTask::kReacher) {
    fingertip_body_ = mj_name2id(m, mjOBJ_BODY, "fingertip");
    target_body_ = mj_name2id(m, mjOBJ_BODY, "target");
  }
}

MujocoEnv::~MujocoEnv() { mj_deleteData(data_); }

void MujocoEnv::reset(std::uint64_t seed, std::span<double> observation) {
  if (static_cast<int>(observation.size()) != spec_.observation_size)
    throw std::invalid_argument(spec_.name + ": observation buffer has the wrong size");
  const mjModel* m = model_->get();
  rng_.seed(seed);
  std::uniform_real_distribution<double> unit(-1.0, 1.0);
  mj_resetData(m, data_);
  switch (config_.task) {
    case MujocoTask::kInvertedPendulum:
    case MujocoTask::kHumanoid: {
      const double noise = config_.task == MujocoTask::kHumanoid ? kHumanoidResetNoise : kPendulumResetNoise;
      for (int i = 0; i < m->nq; ++i) data_->qpos[i] = m->qpos0[i] + noise * unit(rng_);
      for (int i = 0; i < m->nv; ++i) data_->qvel[i] = noise * unit(rng_);
      if (config_.task == MujocoTask::kHumanoid) mju_normalize4(data_->qpos + 3);  // the root's quaternion
      break;
    }
    case MujocoTask::kReacher: {
      for (int i = 0; i < 2; ++i) data_->qpos[i] = m->qpos0[i] + 0.1 * unit(rng_);
      const double r = kReacherTargetRadius_m * std::sqrt(0.5 * (unit(rng_) + 1)), a = std::numbers::pi * unit(rng_);
      data_->qpos[2] = r * std::cos(a);
      data_->qpos[3] = r * std::sin(a);
      for (int i = 0; i < 2; ++i) data_->qvel[i] = 0.005 * unit(rng_);
      data_->qvel[2] = data_->qvel[3] = 0;
      break;
    }
  }
  mj_forward(m, data_);
  if (config_.task == MujocoTask::kHumanoid) mj_rnePostConstraint(m, data_);
  elapsed_steps_ = 0;
  episode_diverged_ = false;
  observe(observation);
}

bool MujocoEnv::state_finite() const {
  const mjModel* m = model_->get();
  for (int i = 0; i < m->nq; ++i)
    if (!std::isfinite(data_->qpos[i])) return false;
  for (int i = 0; i < m->nv; ++i)
    if (!std::isfinite(data_->qvel[i])) return false;
  return true;
}

double MujocoEnv::com_x() const {
  const mjModel* m = model_->get();
  double mass = 0, x = 0;
  for (int b = 1; b < m->nbody; ++b) {
    mass += m->body_mass[b];
    x += m->body_mass[b] * data_->xipos[3 * b];
  }
  return x / mass;
}

StepResult MujocoEnv::step(std::span<const double> action, std::span<double> observation) {
  check_step_arguments(spec_, action, observation);
  const mjModel* m = model_->get();
  for (int i = 0; i < m->nu; ++i) data_->ctrl[i] = std::clamp(action[i], spec_.action_low[i], spec_.action_high[i]);
  const double com_before = config_.task == MujocoTask::kHumanoid ? com_x() : 0.0;
  const int bad_accelerations = data_->warning[mjWARN_BADQACC].number;
  for (int k = 0; k < frame_skip_ && !episode_diverged_; ++k) mj_step(m, data_);
  if (!episode_diverged_ && (!state_finite() || data_->warning[mjWARN_BADQACC].number != bad_accelerations)) {
    episode_diverged_ = true;
    ++diverged_episodes_;
    mj_resetData(m, data_);  // keeps the observation finite; the episode is over
    mj_forward(m, data_);
  }
  if (config_.task == MujocoTask::kHumanoid) mj_rnePostConstraint(m, data_);
  ++elapsed_steps_;
  StepResult r;
  r.info.elapsed_steps = elapsed_steps_;
  r.info.time_s = static_cast<double>(elapsed_steps_) * spec_.control_period_s;
  r.info.diverged = episode_diverged_;
  r.terminated = episode_diverged_ || is_terminal();
  r.truncated = !r.terminated && elapsed_steps_ >= spec_.max_episode_steps;
  r.reward = episode_diverged_ ? 0.0 : reward(com_before);
  observe(observation);
  return r;
}

bool MujocoEnv::is_terminal() const {
  switch (config_.task) {
    case MujocoTask::kInvertedPendulum:
      return std::abs(data_->qpos[1]) > kPendulumMaxAngle_rad;
    case MujocoTask::kReacher:
      return false;
    case MujocoTask::kHumanoid: {
      const double z = data_->qpos[2];
      return !(z > kHumanoidMinHeight_m && z < kHumanoidMaxHeight_m);
    }
  }
  return false;
}

double MujocoEnv::reward(double com_x_before) const {
  const mjModel* m = model_->get();
  switch (config_.task) {
    case MujocoTask::kInvertedPendulum:
      return 1.0;
    case MujocoTask::kReacher: {
      const double* tip = data_->xpos + 3 * fingertip_body_;
      const double* target = data_->xpos + 3 * target_body_;
      const double distance = std::hypot(tip[0] - target[0], tip[1] - target[1], tip[2] - target[2]);
      return -distance - (data_->ctrl[0] * data_->ctrl[0] + data_->ctrl[1] * data_->ctrl[1]);
    }
    case MujocoTask::kHumanoid: {
      double effort = 0;
      for (int i = 0; i < m->nu; ++i) effort += data_->ctrl[i] * data_->ctrl[i];
      return 1.25 * (com_x() - com_x_before) / spec_.control_period_s + 5.0 - 0.1 * effort;
    }
  }
  return 0.0;
}

void MujocoEnv::observe(std::span<double> o) const {
  const mjModel* m = model_->get();
  const mjData* d = data_;
  switch (config_.task) {
    case MujocoTask::kInvertedPendulum:
      o[0] = d->qpos[0];
      o[1] = d->qpos[1];
      o[2] = d->qvel[0];
      o[3] = d->qvel[1];
      return;
    case MujocoTask::kReacher: {
      o[0] = std::cos(d->qpos[0]);
      o[1] = std::cos(d->qpos[1]);
      o[2] = std::sin(d->qpos[0]);
      o[3] = std::sin(d->qpos[1]);
      o[4] = d->qpos[2];
      o[5] = d->qpos[3];
      o[6] = d->qvel[0];
      o[7] = d->qvel[1];
      for (int k = 0; k < 3; ++k) o[8 + k] = d->xpos[3 * fingertip_body_ + k] - d->xpos[3 * target_body_ + k];
      return;
    }
    case MujocoTask::kHumanoid: {
      std::size_t n = 0;
      auto put = [&](const mjtNum* from, int count) {
        for (int i = 0; i < count; ++i) o[n++] = from[i];
      };
      put(d->qpos + 2, m->nq - 2);
      put(d->qvel, m->nv);
      put(d->cinert, 10 * m->nbody);
      put(d->cvel, 6 * m->nbody);
      put(d->qfrc_actuator, m->nv);
      put(d->cfrc_ext, 6 * m->nbody);
      return;
    }
  }
}

}  // namespace quadcrl::sim
