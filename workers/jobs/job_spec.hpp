// A training job's specification: what `quadcrl train` takes on the command line and what a
// `submit` request carries to quadcrld, listed once in visit_job_fields (see
// workers/jobs/spec_fields.hpp for what the list becomes). Its defaults are those of the
// configurations it fills (TrainerConfig, TrpoConfig, ValueFitConfig, RunBudget,
// WorkerJobConfig), defined there once.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "workers/concurrent/async_update_rule.hpp"
#include "workers/jobs/env_options.hpp"
#include "workers/jobs/task_defaults.hpp"
#include "workers/supervision/job_runner.hpp"
#include "workers/training/serial_trainer.hpp"
#include "workers/training/training_run.hpp"

namespace quadcrl::workers {

struct JobSpec {
  EnvCliOptions env;
  std::string mode = "serial";
  int workers = WorkerJobConfig{}.workers;
  int rollout_threads = TrainerConfig{}.rollout_threads;
  int max_respawns = WorkerJobConfig{}.max_respawns;
  double respawn_window = WorkerJobConfig{}.respawn_window_s;
  std::string policy = "auto";                              // the thesis's lstm (or, resuming, the checkpoint's kind)
  int policy_hidden = TrainerConfig{}.policy_sizes.hidden;  // 0: the policy kind's default
  int policy_trunk = TrainerConfig{}.policy_sizes.trunk;
  double initial_sigma = TrainerConfig{}.initial_sigma;
  std::string value_network = "auto";  // the policy's kind (or, resuming, the checkpoint's)
  int value_hidden = TrainerConfig{}.value_sizes.hidden;
  int value_trunk = TrainerConfig{}.value_sizes.trunk;
  std::int64_t seed = static_cast<std::int64_t>(TrainerConfig{}.seed);
  std::int64_t batch_steps = TrainerConfig{}.batch_steps;
  std::int64_t max_steps = RunBudget{}.max_steps;
  double max_seconds = RunBudget{}.max_seconds;
  double stop_timeout = kStopTimeoutS;
  double heartbeat_timeout = WorkerJobConfig{}.heartbeat_timeout_s;
  int envs = TrainerConfig{}.envs;
  int checkpoint_every = RunBudget{}.checkpoint_every;
  int keep_checkpoints = RunBudget{}.keep_checkpoints;
  int eval_every = RunBudget{}.eval_every;
  int eval_episodes = RunBudget{}.eval_episodes;
  double gamma = policy::GaeConfig{}.gamma;
  double lambda = policy::GaeConfig{}.lambda;
  double reward_scale = TrainerConfig{}.reward_scale;
  std::string normalize_observations = "auto";  // on (or, resuming, as the checkpoint was trained)
  double max_kl = policy::TrpoConfig{}.max_kl;
  int cg_iterations = policy::TrpoConfig{}.cg_iterations;
  double cg_damping = policy::TrpoConfig{}.cg_damping;
  int line_search_steps = policy::TrpoConfig{}.line_search_steps;
  double backtrack_ratio = policy::TrpoConfig{}.backtrack_ratio;
  int fisher_subsample = policy::TrpoConfig{}.fisher_subsample;
  std::string value_targets = TrainerConfig{}.lambda_returns ? "lambda" : "monte-carlo";
  int value_iterations = policy::ValueFitConfig{}.max_iterations;
  int value_window = policy::ValueFitConfig{}.window;
  int value_subsample = policy::ValueFitConfig{}.subsample;
  double value_relative_decrease = policy::ValueFitConfig{}.relative_decrease;
  int bptt_truncation = policy::TrpoConfig{}.bptt_truncation;
  std::string async_update = async_update_name(AsyncUpdateRule{}.update);
  int async_max_staleness = AsyncUpdateRule{}.max_staleness;
  std::string resume;              // warm start: θ, φ, normaliser and counters of this checkpoint
  std::string warm_start;          // demonstrations (CSV or SOIAM memory) cloned before TRPO (workers/demos/warm_start.hpp)
  std::vector<std::string> hosts;  // one MPI rank each (workers/jobs/hosts.hpp); none: this host alone
  std::string hostfile;            // or the hosts of this file
};

template <class Spec, class Visitor>
void visit_job_fields(Spec& s, Visitor& v) {
  visit_env_fields(s.env, v, kAllTasks);
  v.choice("mode", s.mode, {"serial", "sync", "async"},
           "Training mode (sync: forked workers compute one update data-parallel; async: forked workers share θ, φ "
           "HOGWILD-style)");
  v.integer("workers", s.workers, 1, 256, "Rollout worker processes (sync, async)");
  v.integer("rollout_threads", s.rollout_threads, 1, 64,
            "Threads stepping each process's environments (serial: the job's one process; sync, async: each worker)");
  v.integer("max_respawns", s.max_respawns, 0, 1000,
            "Dead workers respawned within any respawn_window seconds; one more ends the job (sync, async)");
  v.number("respawn_window", s.respawn_window, 1.0, 1e7, "Seconds over which max_respawns counts (sync, async)");
  v.choice("policy", s.policy, {"auto", "lstm", "mlp"},
           "Policy (lstm: the thesis's dense 128 → LSTM 128; mlp: 64-64; auto: lstm, or resuming, the checkpoint's kind, "
           "which a kind given must equal)");
  v.integer("policy_hidden", s.policy_hidden, 0, 4096,
            "Width of the policy's dense layer (0: lstm 128, mlp 64; resuming: the checkpoint's)");
  v.integer("policy_trunk", s.policy_trunk, 0, 4096,
            "Width of the policy's LSTM or second dense layer (0: lstm 128, mlp 64; resuming: the checkpoint's)");
  v.number("initial_sigma", s.initial_sigma, 0.01, 10.0, "Initial σ of the actions (normalised units) of a fresh policy");
  v.choice("value_network", s.value_network, {"auto", "lstm", "mlp"},
           "Value network (auto: the policy's kind, as the thesis's; resuming: the checkpoint's)");
  v.integer("value_hidden", s.value_hidden, 0, 4096,
            "Width of the value network's dense layer (0: the policy's if of its kind, else lstm 128, mlp 64; "
            "resuming: the checkpoint's)");
  v.integer("value_trunk", s.value_trunk, 0, 4096,
            "Width of the value network's LSTM or second dense layer (0: as for --value-hidden)");
  v.integer("seed", s.seed, std::int64_t{0}, std::int64_t{1} << 53, "Seed of the parameters and the environments");
  v.integer("batch_steps", s.batch_steps, std::int64_t{1}, std::int64_t{10'000'000},
            "Env steps per update (whole episodes are kept)");
  v.integer("max_steps", s.max_steps, std::int64_t{1}, std::int64_t{1} << 40, "Budget in env steps (counted across resumes)");
  v.number("max_seconds", s.max_seconds, 0.0, 1e7, "Budget in wall-clock seconds (0: none)");
  v.number("stop_timeout", s.stop_timeout, 1.0, 86400.0,
           "Seconds a job may take to stop once told to (cancel, shutdown, past max_seconds); then its processes are killed");
  v.number("heartbeat_timeout", s.heartbeat_timeout, 1.0, 86400.0,
           "Seconds without a finished update after which user code counts as stuck: a worker is killed and respawned "
           "(sync, async); a serial job of quadcrld fails saying so (longer than an update with its evaluation and "
           "checkpoint)");
  v.integer("envs", s.envs, 1, 1024, "Environments stepped together (split among the workers)");
  v.integer("checkpoint_every", s.checkpoint_every, 1, 1'000'000, "Updates between checkpoints");
  v.integer("keep_checkpoints", s.keep_checkpoints, 1, 100, "Checkpoints kept: checkpoint.qcrl, checkpoint.1.qcrl, …");
  v.integer("eval_every", s.eval_every, 0, 1'000'000, "Evaluate the mean-action policy every N updates (eval.csv, best.qcrl)");
  v.integer("eval_episodes", s.eval_episodes, 1, 1000, "Episodes per evaluation");
  v.number("gamma", s.gamma, 0.001, 1.0, "Discount γ");
  v.number("lambda", s.lambda, 0.0, 1.0, "GAE λ");
  v.number("reward_scale", s.reward_scale, 1e-6, 1e6,
           "Rewards are multiplied by it before GAE (metrics.csv and eval.csv report the task's own returns)");
  v.choice("normalize_observations", s.normalize_observations, {"auto", "on", "off"},
           "Running observation normaliser (auto: on; resuming: as the checkpoint was trained; with warm_start: off; on "
           "with warm_start: started from the demonstrations'; off: raw observations)");
  v.number("max_kl", s.max_kl, 1e-6, 0.5, "TRPO step size δ");
  v.integer("cg_iterations", s.cg_iterations, 1, 1000, "Conjugate-gradient iterations per TRPO step");
  v.number("cg_damping", s.cg_damping, 0.0, 1e3, "Damping added to the Fisher matrix in the conjugate gradient");
  v.integer("line_search_steps", s.line_search_steps, 1, 100, "Backtracking line-search trials per TRPO step");
  v.number("backtrack_ratio", s.backtrack_ratio, 0.01, 0.99, "Step shrink factor per line-search trial");
  v.integer("fisher_subsample", s.fisher_subsample, 1, 1000, "Fisher-vector products on every k-th sequence");
  v.choice("value_targets", s.value_targets, {"monte-carlo", "lambda"},
           "Value-fit targets (monte-carlo: discounted returns, the thesis's; lambda: λ-returns, A + V)");
  v.integer("value_iterations", s.value_iterations, 1, 10000, "L-BFGS iterations per value fit");
  v.integer("value_window", s.value_window, 0, 1'000'000,
            "Fit the value network on windows of N steps starting from stored LSTM states (0: whole sequences)");
  v.integer("value_subsample", s.value_subsample, 0, 1000,
            "Fit the value network on every k-th window, another one each update (0: 4 for an LSTM value network, 1 for an MLP)");
  v.number("value_relative_decrease", s.value_relative_decrease, 0.0, 0.999,
           "End the value fit once an L-BFGS iteration lowers the loss by less than this fraction (0: never)");
  v.integer("bptt_truncation", s.bptt_truncation, 0, 1'000'000,
            "Truncate backpropagation through time every N steps (0: whole episodes)");
  v.choice("async_update", s.async_update, {"scaled", "split_kl", "unscaled"},
           "How an async worker's change enters θ, φ (scaled: Δ/N, the thesis's Algorithm 4; split_kl: Δ whole, each worker's "
           "trust region δ/N; unscaled: Δ whole, δ each)");
  v.integer("async_max_staleness", s.async_max_staleness, 0, 1'000'000,
            "Async: refuse a change computed from θ more than this many updates old (0: never)");
  v.path("resume", s.resume, "Continue from this checkpoint (an absolute path in a job spec)");
  v.path("warm_start", s.warm_start,
         "Hover: clone the policy's mean action and fit the value network on these demonstrations (a quadcrl demo CSV or "
         "a SOIAM memory file), then train (an absolute path in a job spec; not again when resuming)");
  v.hosts("hosts", s.hosts,
          "Run the job over MPI on these hosts, one rank of `workers` workers each (NAME[:WORKERS]; a name twice: two "
          "ranks on it; sync, async): train execs mpirun, quadcrld its configured mpirun");
  v.path("hostfile", s.hostfile, "As hosts, from this file: one host a line, its first word ('#' starts a comment)");
}

// Checks hosts and hostfile against the rest of the spec — not both, mode sync or async, the
// same workers on every host, which become `workers` — and throws FieldError if they do not fit.
// add_job_options and job_spec_from_json call it.
void check_hosts_fit(JobSpec& spec);

nlohmann::json to_json(const JobSpec& spec);
// Strict: throws FieldError naming the first bad or unknown field. The task's defaults fill
// the fields it does not hold.
JobSpec job_spec_from_json(const nlohmann::json& json, const TaskDefaults& defaults = task_defaults());

}  // namespace quadcrl::workers
