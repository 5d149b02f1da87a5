// The names of the MuJoCo tasks of thesis chapter 4 and what an environment of one is built
// from — everything of them that needs no MuJoCo, so that a quadcrl built without it
// (QUADCRL_MUJOCO=OFF) still knows the names and says why it cannot run them. The tasks
// themselves: sim/mujoco/mujoco_env.hpp.
#pragma once

#include <cstdint>
#include <filesystem>
#include <memory>
#include <string>

#include "sim/env.hpp"

namespace quadcrl::sim {

enum class MujocoTask { kInvertedPendulum, kReacher, kHumanoid };

bool is_mujoco_task(const std::string& name);
// "mujoco:inverted-pendulum" | "mujoco:reacher" | "mujoco:humanoid"; throws std::invalid_argument.
MujocoTask parse_mujoco_task(const std::string& name);

struct MujocoConfig {
  MujocoTask task = MujocoTask::kInvertedPendulum;
  std::filesystem::path model;         // empty: the task's own model file
  std::int64_t max_episode_steps = 0;  // 0: the task's default
};

// Whether this build has MuJoCo (QUADCRL_MUJOCO).
bool mujoco_built();
// A MuJoCo task's environment. Throws std::runtime_error for a model that does not load, and
// in a build without MuJoCo, saying so.
std::unique_ptr<Env> make_mujoco_env(const MujocoConfig& config);

}  // namespace quadcrl::sim
