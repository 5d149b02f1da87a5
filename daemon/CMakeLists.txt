add_library(quadcrl_client
  atomic_file.cpp
  fly_command.cpp
  plot.cpp
)
target_include_directories(quadcrl_client PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(quadcrl_client PUBLIC quadcrl_sim nlohmann_json::nlohmann_json CLI11::CLI11)

add_executable(quadcrl quadcrl_main.cpp)
target_link_libraries(quadcrl PRIVATE quadcrl_client)
