# What quadcrld, soiamd and the client share: the line server, the daemon runtime, the log,
# the JSON-lines conventions and the socket client. Nothing of the simulator or the workers.
add_library(quadcrl_daemon_common
  credentials.cpp
  daemon_connection.cpp
  daemon_runtime.cpp
  json_lines.cpp
  line_server.cpp
  log.cpp
  unix_socket.cpp
)
target_include_directories(quadcrl_daemon_common PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(quadcrl_daemon_common PUBLIC nlohmann_json::nlohmann_json CLI11::CLI11 PkgConfig::SYSTEMD)
