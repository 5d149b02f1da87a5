find_package(PkgConfig REQUIRED)
pkg_check_modules(SYSTEMD REQUIRED IMPORTED_TARGET libsystemd)

# What the client and the daemon share: job specs, the protocol, the commands.
add_library(quadcrl_client
  client_commands.cpp
  demo_command.cpp
  env_options.cpp
  eval_command.cpp
  fly_command.cpp
  job_spec.cpp
  plot.cpp
  progress.cpp
  soiam_learn_command.cpp
  soiam_local.cpp
  protocol.cpp
  soiam_client.cpp
  soiam_protocol.cpp
  spec_fields.cpp
  train_command.cpp
  training_job.cpp
)
target_include_directories(quadcrl_client PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(quadcrl_client PUBLIC quadcrl_workers nlohmann_json::nlohmann_json CLI11::CLI11)
target_compile_options(quadcrl_client PRIVATE ${QUADCRL_EIGEN_WARNING_FLAGS})

add_library(quadcrl_daemon
  job_process.cpp
  job_table.cpp
  line_server.cpp
  log.cpp
  server.cpp
  soiam_server.cpp
)
target_include_directories(quadcrl_daemon PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(quadcrl_daemon PUBLIC quadcrl_client PkgConfig::SYSTEMD)
target_compile_options(quadcrl_daemon PRIVATE ${QUADCRL_EIGEN_WARNING_FLAGS})

add_executable(quadcrl quadcrl_main.cpp)
target_link_libraries(quadcrl PRIVATE quadcrl_client)

add_executable(quadcrld quadcrld_main.cpp)
target_link_libraries(quadcrld PRIVATE quadcrl_daemon)

add_executable(soiamd soiamd_main.cpp)
target_link_libraries(soiamd PRIVATE quadcrl_daemon)

install(TARGETS quadcrl quadcrld soiamd RUNTIME DESTINATION bin)
install(FILES systemd/quadcrld.service systemd/quadcrld.socket systemd/soiamd.service systemd/soiamd.socket
        DESTINATION lib/systemd/system)
install(FILES ${PROJECT_SOURCE_DIR}/docs/protocol.md DESTINATION share/doc/quadcrl)
