add_library(quadcrl_workers
  async_update.cpp
  async_update_rule.cpp
  async_worker.cpp
  background_evaluator.cpp
  checkpointer.cpp
  child_process.cpp
  evaluation.cpp
  job_runner.cpp
  metrics_drain.cpp
  policy_controller.cpp
  rollout.cpp
  step_threads.cpp
  serial_trainer.cpp
  shared_state.cpp
  sync_worker.cpp
  training_run.cpp
  worker_pool.cpp
  worker_process.cpp
  demos/demo_recorder.cpp
  demos/demonstration.cpp
  demos/soiam_controller.cpp
  demos/warm_start.cpp
  jobs/env_options.cpp
  jobs/hosts.cpp
  jobs/job_spec.cpp
  jobs/spec_fields.cpp
  jobs/task_defaults.cpp
  jobs/training_job.cpp
)
target_include_directories(quadcrl_workers PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(quadcrl_workers PUBLIC quadcrl_sim quadcrl_policy quadcrl_soiam quadcrl_shm
                                             nlohmann_json::nlohmann_json CLI11::CLI11)
target_compile_options(quadcrl_workers PRIVATE ${QUADCRL_EIGEN_WARNING_FLAGS})
# Several hosts under mpirun (workers/mpi_world.hpp); without MPI, a world of one rank.
if(QUADCRL_MPI)
  target_sources(quadcrl_workers PRIVATE mpi_world.cpp mpi_proxy.cpp)
  target_link_libraries(quadcrl_workers PRIVATE MPI::MPI_CXX)
else()
  target_sources(quadcrl_workers PRIVATE mpi_none.cpp)
endif()
