add_library(quadcrl_shm parameter_store.cpp metrics_ring.cpp shared_statistics.cpp sync_control.cpp sync_group.cpp)
target_include_directories(quadcrl_shm PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(quadcrl_shm PUBLIC Boost::headers quadcrl_faults PRIVATE rt)
