# Crash points (QUADCRL_CRASH_AT): below every room, so that each can name its windows.
add_library(quadcrl_faults crash_point.cpp)
target_include_directories(quadcrl_faults PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(quadcrl_faults PUBLIC quadcrl_core)
