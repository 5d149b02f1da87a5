# Below every room: the one clock (header only), the one liveness test and the one lock of a
# resource a single process may write.
add_library(quadcrl_core exclusive_lock.cpp process_identity.cpp)
target_include_directories(quadcrl_core PUBLIC ${PROJECT_SOURCE_DIR})
