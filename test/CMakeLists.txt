include(GoogleTest)

# One test program per folder under test; each file mirrors the source it tests.
function(quadcrl_test name)
  add_executable(${name} ${ARGN})
  target_link_libraries(${name} PRIVATE GTest::gtest_main ${QUADCRL_TEST_LIBS})
  target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR})
  target_compile_definitions(${name} PRIVATE QUADCRL_BINARY_DIR="${PROJECT_BINARY_DIR}")
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES LABELS unit)
endfunction()

set(QUADCRL_TEST_LIBS quadcrl_sim)
quadcrl_test(sim_test
  allocation_counter.cpp
  sim/cvode_quad_test.cpp
  sim/disturbance_test.cpp
  sim/flight_metrics_test.cpp
  sim/quad_physics_test.cpp
  sim/quad_state_test.cpp
  sim/quad_task_test.cpp
)

set(QUADCRL_TEST_LIBS quadcrl_client)
quadcrl_test(client_test
  daemon/fly_command_test.cpp
)
add_dependencies(client_test quadcrl)

if(QUADCRL_BUILD_BENCHMARKS)
  add_subdirectory(bench)
endif()

set(QUADCRL_TEST_LIBS quadcrl_policy)
quadcrl_test(policy_test
  policy/gaussian_policy_test.cpp
  policy/network_test.cpp
)
target_compile_options(policy_test PRIVATE -Wno-maybe-uninitialized)
