# quadcrld: the parameter daemon — control socket, job table, job processes.
add_library(quadcrl_quadcrld
  job_files.cpp
  job_process.cpp
  job_recorder.cpp
  job_segments.cpp
  job_supervisor.cpp
  job_table.cpp
  protocol.cpp
  server.cpp
  submit_checks.cpp
)
target_include_directories(quadcrl_quadcrld PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(quadcrl_quadcrld PUBLIC quadcrl_workers quadcrl_daemon_common quadcrl_core)
target_compile_options(quadcrl_quadcrld PRIVATE ${QUADCRL_EIGEN_WARNING_FLAGS})

add_executable(quadcrld quadcrld_main.cpp)
target_link_libraries(quadcrld PRIVATE quadcrl_quadcrld)
set_target_properties(quadcrld PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bin)
install(TARGETS quadcrld RUNTIME DESTINATION bin)
