add_library(quadcrl_client
  env_options.cpp
  eval_command.cpp
  fly_command.cpp
  plot.cpp
  progress.cpp
  train_command.cpp
)
target_include_directories(quadcrl_client PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(quadcrl_client PUBLIC quadcrl_workers nlohmann_json::nlohmann_json CLI11::CLI11)

add_executable(quadcrl quadcrl_main.cpp)
target_link_libraries(quadcrl PRIVATE quadcrl_client)
target_compile_options(quadcrl_client PRIVATE ${QUADCRL_EIGEN_WARNING_FLAGS})
