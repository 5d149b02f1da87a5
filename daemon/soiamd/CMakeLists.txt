# soiamd: the SOIAM memory service, and the client side of its protocol. It needs the
# SOIAM library and daemon/common only: no simulator, no workers, no ODE, SUNDIALS or MuJoCo.
add_library(quadcrl_soiamd pool_options_cli.cpp soiam_client.cpp soiam_protocol.cpp soiam_server.cpp)
target_include_directories(quadcrl_soiamd PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(quadcrl_soiamd PUBLIC quadcrl_soiam quadcrl_daemon_common quadcrl_core)

add_executable(soiamd soiamd_main.cpp)
target_link_libraries(soiamd PRIVATE quadcrl_soiamd)
set_target_properties(soiamd PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bin)
install(TARGETS soiamd RUNTIME DESTINATION bin)
