// The job spec's and the environment's fields as options of a command-line command (CLI11):
// what `quadcrl train`, `submit`, `fly`, `eval` and `demo` take. Apart from the specs
// themselves (workers/jobs/job_spec.hpp, env_options.hpp), so that only the programs that
// parse command lines depend on CLI11.
#pragma once

#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "workers/jobs/env_options.hpp"
#include "workers/jobs/job_spec.hpp"

namespace quadcrl::workers {

// Adds --task (one of `tasks`), --seconds, --wind, --gusts, --actuator-noise, --start, --altitude,
// --estimate-error, --estimate-smoothing, --velocity-noise, --latency, --physics, --model,
// --episode-steps.
void add_env_options(CLI::App& command, EnvCliOptions& options, const std::vector<std::string>& tasks);

// Every job field as an option; also fills, once the command is parsed, the task's defaults
// of the options not given (workers/jobs/task_defaults.hpp).
void add_job_options(CLI::App& command, JobSpec& spec, const TaskDefaults& defaults = task_defaults());

}  // namespace quadcrl::workers
