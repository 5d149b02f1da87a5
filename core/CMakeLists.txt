# Below every room: the one clock (header only) and the one liveness test.
add_library(quadcrl_core process_identity.cpp)
target_include_directories(quadcrl_core PUBLIC ${PROJECT_SOURCE_DIR})
