// A quadcrl built without MuJoCo (QUADCRL_MUJOCO=OFF): its tasks are named, not run.
#include <stdexcept>

#include "sim/mujoco/mujoco_task.hpp"

namespace quadcrl::sim {

bool mujoco_built() { return false; }

std::unique_ptr<Env> make_mujoco_env(const MujocoConfig&) {
  throw std::runtime_error(
      "this quadcrl was built without MuJoCo (QUADCRL_MUJOCO=OFF): install libmujoco-dev "
      "(scripts/setup-deps) and build it again to run the MuJoCo tasks");
}

}  // namespace quadcrl::sim
