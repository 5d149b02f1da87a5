// The MuJoCo tasks of thesis chapter 4 (§4.6) behind the Env interface, on Debian's
// libmujoco 2.2:
//   mujoco:inverted-pendulum — our cart (±1 m slide) and 0.6 m pole; observation: cart
//       position, pole angle, their velocities; action: the cart motor in [−3, 3]; 0.04 s per
//       step (2 × 0.02 s, RK4); reward +1 per step (the thesis's binary reward); terminal
//       when |angle| > 0.2 rad; reset noise ±0.01; 1,000 steps by default (the thesis: 3,000).
//   mujoco:reacher — our planar 2-link arm (0.1 m links) and a target uniform in a disc of
//       0.2 m; observation (11): cos and sin of both joints, the target, both joint
//       velocities, fingertip − target (x, y, z); action: two motors in [−1, 1]; 0.02 s per
//       step; reward −|fingertip − target| − Σa²; no terminal state; 50 steps by default.
//   mujoco:humanoid — MuJoCo's own humanoid as Debian's libmujoco-samples installs it (27
//       DoF, 21 motors); observation: qpos without the root's x and y, qvel, the bodies'
//       inertias and velocities, actuator forces, external contact forces; reward
//       1.25 × forward velocity of the centre of mass + 5 − 0.1 Σ ctrl²; terminal when the
//       torso's height leaves (1.0, 2.0) m; 0.015 s per step (3 × 0.005 s); 1,000 steps.
// A non-finite state (or MuJoCo's bad-acceleration warning) ends the episode as terminated
// and is counted, as in the quadcopter tasks.
//
// The model (mjModel) is constant and loaded once per process per file, shared by every
// environment of the process; each environment owns its mjData. Not thread-safe; step()
// does not allocate.
#pragma once

#include <cstdint>
#include <filesystem>
#include <memory>
#include <random>
#include <string>

#include <mujoco/mujoco.h>

#include "sim/env.hpp"
#include "sim/mujoco/mujoco_task.hpp"

namespace quadcrl::sim {

// The task's own model file: ours (QUADCRL_MODEL_DIR, the share/quadcrl/mujoco folder
// nearest above the running program, or the configured installation's) or Debian's humanoid. Throws std::runtime_error saying
// what to install.
std::filesystem::path default_mujoco_model(MujocoTask task);

// A loaded model, shared within the process (mjModel is read-only after loading).
class MujocoModel {
 public:
  // Throws std::runtime_error naming the file and MuJoCo's message.
  static std::shared_ptr<const MujocoModel> load(const std::filesystem::path& xml);
  explicit MujocoModel(mjModel* model) : model_(model) {}
  ~MujocoModel() { mj_deleteModel(model_); }
  MujocoModel(const MujocoModel&) = delete;
  MujocoModel& operator=(const MujocoModel&) = delete;
  const mjModel* get() const { return model_; }

 private:
  mjModel* model_;
};

class MujocoEnv final : public Env {
 public:
  // Throws std::runtime_error when the model cannot be loaded or does not fit the task
  // (naming the file and the mismatch), std::invalid_argument for a bad episode limit.
  explicit MujocoEnv(const MujocoConfig& config);
  ~MujocoEnv() override;
  MujocoEnv(const MujocoEnv&) = delete;
  MujocoEnv& operator=(const MujocoEnv&) = delete;

  const EnvSpec& spec() const override { return spec_; }
  void reset(std::uint64_t seed, std::span<double> observation) override;
  StepResult step(std::span<const double> action, std::span<double> observation) override;

  const mjModel* model() const { return model_->get(); }
  mjData* data() { return data_; }  // tests set hand-made states through it
  // Writes the observation of the current mjData (after a hand-made state: mj_forward first).
  void observe(std::span<double> observation) const;
  bool is_terminal() const;
  std::int64_t diverged_episodes() const { return diverged_episodes_; }

 private:
  double reward(double com_x_before) const;
  double com_x() const;
  bool state_finite() const;

  const MujocoConfig config_;
  const std::filesystem::path model_path_;
  const std::shared_ptr<const MujocoModel> model_;
  const EnvSpec spec_;
  const int frame_skip_;
  mjData* data_;
  std::mt19937_64 rng_;
  std::int64_t elapsed_steps_ = 0;
  bool episode_diverged_ = false;
  std::int64_t diverged_episodes_ = 0;
  int fingertip_body_ = -1, target_body_ = -1;  // the reacher's, by name
};

}  // namespace quadcrl::sim
