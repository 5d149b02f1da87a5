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
  version.cpp
  work_queue.cpp
)
target_include_directories(quadcrl_daemon_common PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(quadcrl_daemon_common PUBLIC nlohmann_json::nlohmann_json CLI11::CLI11 Threads::Threads)
if(QUADCRL_SYSTEMD)
  target_sources(quadcrl_daemon_common PRIVATE service_manager.cpp)
  target_link_libraries(quadcrl_daemon_common PRIVATE PkgConfig::SYSTEMD)
else()
  target_sources(quadcrl_daemon_common PRIVATE service_manager_none.cpp)
endif()

# The commit the build was made from (git describe: the tag, commits since, -dirty), for
# --version: looked up at every build, not only when CMake configures.
find_package(Git QUIET)
add_custom_target(quadcrl_version_commit
  COMMAND ${CMAKE_COMMAND} -DSOURCE_DIR=${PROJECT_SOURCE_DIR} -DGIT_EXECUTABLE=${GIT_EXECUTABLE}
          -DOUTPUT=${PROJECT_BINARY_DIR}/generated/daemon/common/version_commit.hpp
          -P ${CMAKE_CURRENT_SOURCE_DIR}/write_version_commit.cmake
  BYPRODUCTS ${PROJECT_BINARY_DIR}/generated/daemon/common/version_commit.hpp)
add_dependencies(quadcrl_daemon_common quadcrl_version_commit)
target_include_directories(quadcrl_daemon_common PRIVATE ${PROJECT_BINARY_DIR}/generated)
set_source_files_properties(version.cpp PROPERTIES COMPILE_DEFINITIONS "QUADCRL_VERSION=\"${PROJECT_VERSION}\"")
