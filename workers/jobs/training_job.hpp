// Running a training job (workers/jobs/job_spec.hpp): the one function `quadcrl train` and
// quadcrld's job processes call, serially or with sync/async workers.
#pragma once

#include <atomic>
#include <filesystem>
#include <functional>
#include <string>

#include "policy/checkpoint.hpp"
#include "workers/jobs/job_spec.hpp"
#include "workers/supervision/job_runner.hpp"
#include "workers/training/training_run.hpp"

namespace quadcrl::workers {

struct JobCallbacks {
  std::function<void(const workers::UpdateReport&)> on_update;
  std::function<void(const std::string&)> log;
};

// The trainer's configuration for the spec. Resuming, the architecture and normalisation are
// the checkpoint's; throws FieldError naming a field the spec gives that contradicts them. A
// warm-started run trains on raw observations unless the spec gives normalize_observations.
TrainerConfig trainer_config(const JobSpec& spec, const policy::Checkpoint* resume = nullptr);

// Runs the job into `out_dir` (checkpoint.qcrl, metrics.csv, eval.csv, best.qcrl) until its
// budget is spent or `signals.stop` is raised; as one rank of `world` under mpirun (sync or
// async mode only), rank 0 writing the folder.
workers::RunResult run_training_job(const JobSpec& spec, const std::filesystem::path& out_dir, workers::RunSignals& signals,
                                    const JobCallbacks& callbacks, const std::string& job_id = "", const MpiWorld& world = {});

}  // namespace quadcrl::workers
