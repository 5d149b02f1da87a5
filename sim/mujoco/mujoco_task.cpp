#include "sim/mujoco/mujoco_task.hpp"

#include <stdexcept>

namespace quadcrl::sim {

bool is_mujoco_task(const std::string& name) { return name.rfind("mujoco:", 0) == 0; }

MujocoTask parse_mujoco_task(const std::string& name) {
  if (name == "mujoco:inverted-pendulum") return MujocoTask::kInvertedPendulum;
  if (name == "mujoco:reacher") return MujocoTask::kReacher;
  if (name == "mujoco:humanoid") return MujocoTask::kHumanoid;
  throw std::invalid_argument("unknown task '" + name +
                              "' (expected mujoco:inverted-pendulum, mujoco:reacher or mujoco:humanoid)");
}

}  // namespace quadcrl::sim
