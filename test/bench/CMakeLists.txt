find_package(benchmark REQUIRED)
add_executable(bench_sim bench_sim.cpp)
target_link_libraries(bench_sim PRIVATE quadcrl_sim PkgConfig::ODE benchmark::benchmark)

add_executable(bench_policy bench_policy.cpp)
target_link_libraries(bench_policy PRIVATE quadcrl_workers benchmark::benchmark)
target_compile_options(bench_policy PRIVATE ${QUADCRL_EIGEN_WARNING_FLAGS})

add_executable(bench_soiam bench_soiam.cpp)
target_link_libraries(bench_soiam PRIVATE quadcrl_soiam benchmark::benchmark)

add_executable(bench_soiamd bench_soiamd.cpp)
target_link_libraries(bench_soiamd PRIVATE quadcrl_soiamd benchmark::benchmark)
target_include_directories(bench_soiamd PRIVATE ${PROJECT_SOURCE_DIR})
target_compile_definitions(bench_soiamd PRIVATE QUADCRL_BINARY_DIR="${PROJECT_BINARY_DIR}")
add_dependencies(bench_soiamd soiamd)

add_executable(bench_quadcrld bench_quadcrld.cpp)
target_link_libraries(bench_quadcrld PRIVATE quadcrl_daemon_common)
target_include_directories(bench_quadcrld PRIVATE ${PROJECT_SOURCE_DIR})
target_compile_definitions(bench_quadcrld PRIVATE QUADCRL_BINARY_DIR="${PROJECT_BINARY_DIR}")
add_dependencies(bench_quadcrld quadcrld quadcrl_test_plugin_hangs)

if(QUADCRL_MUJOCO)
  add_executable(bench_mujoco bench_mujoco.cpp)
  target_link_libraries(bench_mujoco PRIVATE quadcrl_workers benchmark::benchmark)
  target_compile_options(bench_mujoco PRIVATE ${QUADCRL_EIGEN_WARNING_FLAGS})
endif()

# MPI_Allreduce latency for θ-sized vectors (scripts/bench-scale).
if(QUADCRL_MPI)
  add_executable(bench_allreduce bench_allreduce.cpp)
  target_link_libraries(bench_allreduce PRIVATE quadcrl_policy MPI::MPI_CXX)
  target_compile_options(bench_allreduce PRIVATE ${QUADCRL_EIGEN_WARNING_FLAGS})
endif()
