add_library(quadcrl_sim
  quad_params.cpp
  quad_state.cpp
  env.cpp
  rotor_model.cpp
  flight_controller.cpp
  ode_quad.cpp
  cvode_quad.cpp
  disturbance.cpp
  quad_task.cpp
  baseline_controllers.cpp
  cartpole.cpp
  csv.cpp
  env_factory.cpp
  env_plugin.cpp
  flight_metrics.cpp
  flight_runner.cpp
  scripted_pilot.cpp
  waypoints.cpp
  joystick.cpp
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
