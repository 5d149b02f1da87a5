add_library(quadcrl_workers
  async_worker.cpp
  demo_recorder.cpp
  demonstration.cpp
  evaluation.cpp
  job_runner.cpp
  policy_controller.cpp
  rollout.cpp
  serial_trainer.cpp
  soiam_controller.cpp
  sync_worker.cpp
  training_run.cpp
  worker_process.cpp
)
target_include_directories(quadcrl_workers PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(quadcrl_workers PUBLIC quadcrl_sim quadcrl_policy quadcrl_shm)
target_compile_options(quadcrl_workers PRIVATE ${QUADCRL_EIGEN_WARNING_FLAGS})
