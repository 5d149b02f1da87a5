// A training job's specification: what `quadcrl train` takes on the command line and what a
// `submit` request carries to quadcrld, listed once in visit_job_fields (see
// workers/jobs/spec_fields.hpp for what the list becomes). Its defaults are those of the
// configurations it fills (TrainerConfig, TrpoConfig, ValueFitConfig, RunBudget,
// WorkerJobConfig), defined there once.
#pragma once

#include <cstdint>
#include <string>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "workers/job_runner.hpp"
#include "workers/jobs/env_options.hpp"
#include "workers/serial_trainer.hpp"
#include "workers/training_run.hpp"

namespace quadcrl::workers {

struct JobSpec {
  EnvCliOptions env;
  std::string mode = "serial";
  int workers = WorkerJobConfig{}.workers;
  int max_respawns = WorkerJobConfig{}.max_respawns;
  double respawn_window = WorkerJobConfig{}.respawn_window_s;
  std::string policy = policy::trunk_name(TrainerConfig{}.network);
  std::int64_t seed = static_cast<std::int64_t>(TrainerConfig{}.seed);
  std::int64_t batch_steps = TrainerConfig{}.batch_steps;
  std::int64_t max_steps = RunBudget{}.max_steps;
  double max_seconds = RunBudget{}.max_seconds;
  int envs = TrainerConfig{}.envs;
  int checkpoint_every = RunBudget{}.checkpoint_every;
  int keep_checkpoints = RunBudget{}.keep_checkpoints;
  int eval_every = RunBudget{}.eval_every;
  int eval_episodes = RunBudget{}.eval_episodes;
  double max_kl = policy::TrpoConfig{}.max_kl;
  int fisher_subsample = policy::TrpoConfig{}.fisher_subsample;
  int value_iterations = policy::ValueFitConfig{}.max_iterations;
  int bptt_truncation = policy::TrpoConfig{}.bptt_truncation;
  std::string async_update = async_update_name(AsyncUpdateRule{}.update);
  int async_max_staleness = AsyncUpdateRule{}.max_staleness;
  std::string resume;  // warm start: θ, φ, normaliser and counters of this checkpoint
};

template <class Spec, class Visitor>
void visit_job_fields(Spec& s, Visitor& v) {
  visit_env_fields(s.env, v, kAllTasks);
  v.choice("mode", s.mode, {"serial", "sync", "async"},
           "Training mode (sync: forked workers compute one update data-parallel; async: forked workers share θ, φ "
           "HOGWILD-style)");
  v.integer("workers", s.workers, 1, 256, "Rollout worker processes (sync, async)");
  v.integer("max_respawns", s.max_respawns, 0, 1000,
            "Dead workers respawned within any respawn_window seconds; one more ends the job (sync, async)");
  v.number("respawn_window", s.respawn_window, 1.0, 1e7, "Seconds over which max_respawns counts (sync, async)");
  v.choice("policy", s.policy, {"lstm", "mlp"}, "Policy (lstm: the thesis's dense 128 → LSTM 128; mlp: 64-64)");
  v.integer("seed", s.seed, std::int64_t{0}, std::int64_t{1} << 53, "Seed of the parameters and the environments");
  v.integer("batch_steps", s.batch_steps, std::int64_t{1}, std::int64_t{10'000'000},
            "Env steps per update (whole episodes are kept)");
  v.integer("max_steps", s.max_steps, std::int64_t{1}, std::int64_t{1} << 40, "Budget in env steps (counted across resumes)");
  v.number("max_seconds", s.max_seconds, 0.0, 1e7, "Budget in wall-clock seconds (0: none)");
  v.integer("envs", s.envs, 1, 1024, "Environments stepped together (split among the workers)");
  v.integer("checkpoint_every", s.checkpoint_every, 1, 1'000'000, "Updates between checkpoints");
  v.integer("keep_checkpoints", s.keep_checkpoints, 1, 100, "Checkpoints kept: checkpoint.qcrl, checkpoint.1.qcrl, …");
  v.integer("eval_every", s.eval_every, 0, 1'000'000, "Evaluate the mean-action policy every N updates (eval.csv, best.qcrl)");
  v.integer("eval_episodes", s.eval_episodes, 1, 1000, "Episodes per evaluation");
  v.number("max_kl", s.max_kl, 1e-6, 0.5, "TRPO step size δ");
  v.integer("fisher_subsample", s.fisher_subsample, 1, 1000, "Fisher-vector products on every k-th sequence");
  v.integer("value_iterations", s.value_iterations, 1, 10000, "L-BFGS iterations per value fit");
  v.integer("bptt_truncation", s.bptt_truncation, 0, 1'000'000,
            "Truncate backpropagation through time every N steps (0: whole episodes)");
  v.choice("async_update", s.async_update, {"scaled", "split_kl", "unscaled"},
           "How an async worker's change enters θ, φ (scaled: Δ/N, the thesis's Algorithm 4; split_kl: Δ whole, each worker's trust region δ/N; unscaled: Δ whole, δ each)");
  v.integer("async_max_staleness", s.async_max_staleness, 0, 1'000'000,
            "Async: refuse a change computed from θ more than this many updates old (0: never)");
  v.path("resume", s.resume, "Continue from this checkpoint (an absolute path in a job spec)");
}

void add_job_options(CLI::App& command, JobSpec& spec);
nlohmann::json to_json(const JobSpec& spec);
// Strict: throws FieldError naming the first bad or unknown field.
JobSpec job_spec_from_json(const nlohmann::json& json);

}  // namespace quadcrl::workers
