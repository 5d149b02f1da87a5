# The simulator: the Env interface everything talks to (top level), the quadcopter and its
# tasks, the pilots, the cart-pole, MuJoCo's tasks and environment plugins.
add_library(quadcrl_sim
  env_factory.cpp
  csv.cpp
  quadcopter/quad_params.cpp
  quadcopter/quad_state.cpp
  quadcopter/rotor_model.cpp
  quadcopter/flight_controller.cpp
  quadcopter/ode_quad.cpp
  quadcopter/cvode_quad.cpp
  quadcopter/disturbance.cpp
  quadcopter/quad_task.cpp
  quadcopter/baseline_controllers.cpp
  quadcopter/flight_metrics.cpp
  quadcopter/flight_runner.cpp
  quadcopter/waypoints.cpp
  pilots/scripted_pilot.cpp
  pilots/joystick.cpp
  cartpole/cartpole.cpp
  plugins/env_plugin.cpp
  mujoco/mujoco_env.cpp
)
target_include_directories(quadcrl_sim PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(quadcrl_sim
  PUBLIC Eigen3::Eigen
  PRIVATE PkgConfig::ODE SUNDIALS::cvode_shared SUNDIALS::nvecserial_shared
          SUNDIALS::sunnonlinsolfixedpoint_shared)

# MuJoCo (Debian's libmujoco-dev), linked directly: its CMake package names an include
# folder of libqhull that Debian does not install.
find_library(MUJOCO_LIBRARY mujoco REQUIRED)
find_path(MUJOCO_INCLUDE_DIR mujoco/mujoco.h REQUIRED)
include(GNUInstallDirs)
set(QUADCRL_MODEL_INSTALL_DIR ${CMAKE_INSTALL_DATADIR}/quadcrl/mujoco)
target_include_directories(quadcrl_sim SYSTEM PUBLIC ${MUJOCO_INCLUDE_DIR})
target_link_libraries(quadcrl_sim PRIVATE ${MUJOCO_LIBRARY} ${CMAKE_DL_LIBS})
set_source_files_properties(mujoco/mujoco_env.cpp PROPERTIES COMPILE_DEFINITIONS
  "QUADCRL_SOURCE_MODEL_DIR=\"${CMAKE_CURRENT_SOURCE_DIR}/mujoco/models\";QUADCRL_INSTALLED_MODEL_DIR=\"${CMAKE_INSTALL_PREFIX}/${QUADCRL_MODEL_INSTALL_DIR}\"")
install(FILES mujoco/models/inverted_pendulum.xml mujoco/models/reacher.xml DESTINATION ${QUADCRL_MODEL_INSTALL_DIR})
