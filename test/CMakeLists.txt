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

set(QUADCRL_TEST_LIBS quadcrl_sim)
quadcrl_test(sim_test
  allocation_counter.cpp
  sim/cartpole_test.cpp
  sim/chapter3_sim_test.cpp
  sim/cvode_quad_test.cpp
  sim/disturbance_test.cpp
  sim/env_plugin_test.cpp
  sim/flight_metrics_test.cpp
  sim/joystick_test.cpp
  sim/mujoco_env_test.cpp
  sim/quad_physics_test.cpp
  sim/quad_state_test.cpp
  sim/quad_task_test.cpp
)

# Plugins that quadcrl must refuse (sim/env_plugin_test.cpp).
foreach(plugin no_factory wrong_abi)
  add_library(quadcrl_test_plugin_${plugin} MODULE sim/plugins/${plugin}.cpp)
  target_include_directories(quadcrl_test_plugin_${plugin} PRIVATE ${PROJECT_SOURCE_DIR})
  set_target_properties(quadcrl_test_plugin_${plugin} PROPERTIES PREFIX "lib")
endforeach()
add_dependencies(sim_test quadcrl_point_mass quadcrl_test_plugin_no_factory quadcrl_test_plugin_wrong_abi)

set(QUADCRL_TEST_LIBS quadcrl_workers)
quadcrl_test(workers_test
  workers/job_runner_test.cpp
  workers/rollout_test.cpp
  workers/serial_trainer_test.cpp
  workers/soiam_flight_test.cpp
  workers/sync_update_test.cpp
)

set(QUADCRL_TEST_LIBS quadcrl_daemon)
quadcrl_test(client_test
  daemon/daemon_test.cpp
  daemon/fly_command_test.cpp
  daemon/protocol_test.cpp
  daemon/soiamd_test.cpp
  daemon/train_command_test.cpp
)
add_dependencies(client_test quadcrl quadcrld soiamd)
add_dependencies(workers_test quadcrl_point_mass)

if(QUADCRL_BUILD_BENCHMARKS)
  add_subdirectory(bench)
endif()

set(QUADCRL_TEST_LIBS quadcrl_policy)
quadcrl_test(policy_test
  policy/associative_memory_test.cpp
  policy/checkpoint_test.cpp
  policy/data_pool_test.cpp
  policy/gae_test.cpp
  policy/gaussian_policy_test.cpp
  policy/network_test.cpp
  policy/soinn_test.cpp
  policy/trpo_test.cpp
  policy/value_function_test.cpp
)

set(QUADCRL_TEST_LIBS quadcrl_shm)
quadcrl_test(shm_test
  shm/parameter_store_test.cpp
  shm/sync_group_test.cpp
)
