include(GoogleTest)

# One test program per folder under test; each file mirrors the source it tests.
# Test suites whose name ends in "Learning" train for real (seconds to a minute) and carry
# the label "learning"; everything else is "unit". .ci/run runs the unit tests
# again under the sanitizers.
function(quadcrl_test name)
  add_executable(${name} ${ARGN})
  target_link_libraries(${name} PRIVATE GTest::gtest_main ${QUADCRL_TEST_LIBS})
  target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR})
  target_compile_definitions(${name} PRIVATE QUADCRL_BINARY_DIR="${PROJECT_BINARY_DIR}" QUADCRL_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  target_compile_options(${name} PRIVATE ${QUADCRL_EIGEN_WARNING_FLAGS})
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 TEST_FILTER "-*Learning.*" PROPERTIES LABELS unit)
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 TEST_FILTER "*Learning.*" PROPERTIES LABELS learning)
endfunction()

# Counts every heap allocation of the program it is linked into (allocation_counter.hpp).
add_library(quadcrl_allocation_counter OBJECT allocation_counter.cpp)
target_include_directories(quadcrl_allocation_counter PRIVATE ${PROJECT_SOURCE_DIR})

set(QUADCRL_TEST_LIBS quadcrl_sim quadcrl_allocation_counter)
quadcrl_test(sim_test
  allocation_counter_test.cpp
  sim/cartpole/cartpole_test.cpp
  sim/mujoco/mujoco_env_test.cpp
  sim/pilots/joystick_test.cpp
  sim/plugins/env_plugin_test.cpp
  sim/quadcopter/chapter3_sim_test.cpp
  sim/quadcopter/cvode_quad_test.cpp
  sim/quadcopter/disturbance_test.cpp
  sim/quadcopter/flight_metrics_test.cpp
  sim/quadcopter/quad_physics_test.cpp
  sim/quadcopter/quad_state_test.cpp
  sim/quadcopter/quad_task_test.cpp
)

# Plugins that quadcrl must refuse (sim/plugins/env_plugin_test.cpp).
foreach(plugin no_factory wrong_abi)
  add_library(quadcrl_test_plugin_${plugin} MODULE sim/plugins/${plugin}.cpp)
  target_include_directories(quadcrl_test_plugin_${plugin} PRIVATE ${PROJECT_SOURCE_DIR})
  set_target_properties(quadcrl_test_plugin_${plugin} PROPERTIES PREFIX "lib")
endforeach()
# allocation_counter_test.cpp calls ODE itself.
target_link_libraries(sim_test PRIVATE PkgConfig::ODE)
add_dependencies(sim_test quadcrl_point_mass quadcrl_test_plugin_no_factory quadcrl_test_plugin_wrong_abi)

set(QUADCRL_TEST_LIBS quadcrl_policy quadcrl_soiam quadcrl_allocation_counter)
quadcrl_test(policy_test
  policy/checkpoint_test.cpp
  policy/networks/gaussian_policy_test.cpp
  policy/networks/network_test.cpp
  policy/networks/value_function_test.cpp
  policy/soiam/associative_memory_test.cpp
  policy/soiam/data_pool_test.cpp
  policy/soiam/soinn_test.cpp
  policy/trpo/gae_test.cpp
  policy/trpo/trpo_test.cpp
)

set(QUADCRL_TEST_LIBS quadcrl_shm)
quadcrl_test(shm_test
  shm/parameter_store_test.cpp
  shm/sync_group_test.cpp
)

set(QUADCRL_TEST_LIBS quadcrl_workers quadcrl_allocation_counter)
quadcrl_test(workers_test
  workers/demos/soiam_controller_test.cpp
  workers/job_runner_test.cpp
  workers/rollout_test.cpp
  workers/serial_trainer_test.cpp
  workers/sync_reducer_test.cpp
  workers/worker_process_test.cpp
)
add_dependencies(workers_test quadcrl_point_mass)

set(QUADCRL_TEST_LIBS quadcrl_quadcrld quadcrl_client)
quadcrl_test(daemon_test
  daemon/client/fly_command_test.cpp
  daemon/client/train_command_test.cpp
  daemon/quadcrld/protocol_test.cpp
  daemon/quadcrld/server_test.cpp
  daemon/soiamd/soiam_server_test.cpp
)
add_dependencies(daemon_test quadcrl quadcrld soiamd)

if(QUADCRL_BUILD_BENCHMARKS)
  add_subdirectory(bench)
endif()
