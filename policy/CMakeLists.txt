add_library(quadcrl_policy
  atomic_file.cpp
  checkpoint.cpp
  gae.cpp
  gaussian_policy.cpp
  network.cpp
  observation_normalizer.cpp
  reducer.cpp
  soiam/associative_memory.cpp
  soiam/data_pool.cpp
  soiam/memory_file.cpp
  soiam/soinn.cpp
  trpo.cpp
  value_function.cpp
)
target_include_directories(quadcrl_policy PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(quadcrl_policy PUBLIC Eigen3::Eigen)
target_compile_options(quadcrl_policy PRIVATE ${QUADCRL_EIGEN_WARNING_FLAGS})
