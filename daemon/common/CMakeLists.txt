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

# The commit the build was configured from (git describe: the tag, commits since, -dirty),
# for --version; "unknown" when the sources are not a git checkout or git is missing.
find_package(Git QUIET)
set(QUADCRL_GIT_COMMIT unknown)
if(GIT_FOUND)
  execute_process(COMMAND ${GIT_EXECUTABLE} describe --always --dirty --abbrev=12
                  WORKING_DIRECTORY ${PROJECT_SOURCE_DIR} OUTPUT_VARIABLE described
                  OUTPUT_STRIP_TRAILING_WHITESPACE RESULT_VARIABLE described_status ERROR_QUIET)
  if(described_status EQUAL 0 AND described)
    set(QUADCRL_GIT_COMMIT ${described})
  endif()
endif()
set_source_files_properties(version.cpp PROPERTIES COMPILE_DEFINITIONS
  "QUADCRL_VERSION=\"${PROJECT_VERSION}\";QUADCRL_GIT_COMMIT=\"${QUADCRL_GIT_COMMIT}\"")
