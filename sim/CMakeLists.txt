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
  flight_metrics.cpp
  flight_runner.cpp
  scripted_pilot.cpp
  waypoints.cpp
  joystick.cpp
)
target_include_directories(quadcrl_sim PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(quadcrl_sim
  PUBLIC Eigen3::Eigen
  PRIVATE PkgConfig::ODE SUNDIALS::cvode_shared SUNDIALS::nvecserial_shared
          SUNDIALS::sunnonlinsolfixedpoint_shared)
