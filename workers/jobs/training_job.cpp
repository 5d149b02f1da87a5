#include "workers/jobs/training_job.hpp"

#include "policy/checkpoint.hpp"

namespace quadcrl::workers {

namespace {

// The reacher's row of the per-task defaults: trpo_mpi's γ, λ and value targets (the
// λ-returns) instead of the trainer's 0.995, 0.97 and discounted returns. Its episodes are 50
// steps, cut by the time limit; γ = 0.995 discounts over ≈ 200 steps, γ = 0.99 over ≈ 100.
// Measured with batch 1,024 over 6 seeds: −10 in ≈ 98 k env steps instead of ≈ 132 k (3
// seeds), and −4.60 at 1 M instead of −4.97 (docs/results.md, "Reacher sample efficiency
// against trpo_mpi").
void apply_task_defaults(TrainerConfig& c) {
  if (c.task != "mujoco:reacher") return;
  c.gae = {.gamma = 0.99, .lambda = 0.98};
  c.lambda_returns = true;
}

}  // namespace

workers::TrainerConfig trainer_config(const JobSpec& s) {
  workers::TrainerConfig c;
  c.task = s.env.task;
  c.env = s.env.to_env_options();
  c.network = policy::parse_trunk(s.policy);
  c.seed = static_cast<std::uint64_t>(s.seed);
  c.batch_steps = s.batch_steps;
  c.envs = s.envs;
  c.trpo.max_kl = s.max_kl;
  c.trpo.fisher_subsample = s.fisher_subsample;
  c.value_fit.max_iterations = s.value_iterations;
  c.trpo.bptt_truncation = c.value_fit.bptt_truncation = s.bptt_truncation;
  apply_task_defaults(c);
  return c;
}

workers::RunResult run_training_job(const JobSpec& spec, const std::filesystem::path& out_dir, workers::RunSignals& signals,
                                    const JobCallbacks& callbacks, const std::string& job_id) {
  const workers::TrainerConfig config = trainer_config(spec);
  std::optional<policy::Checkpoint> resume;
  if (!spec.resume.empty()) resume = policy::load_checkpoint(spec.resume);
  const workers::RunBudget budget{spec.max_steps,  spec.max_seconds, spec.checkpoint_every, spec.keep_checkpoints,
                                  spec.eval_every, spec.eval_episodes};
  if (spec.mode == "serial") {
    workers::SerialTrainer trainer(config, std::move(resume));
    return workers::run_training(trainer, budget, out_dir, signals, callbacks.on_update);
  }
  const auto mode = spec.mode == "sync" ? workers::WorkerMode::kSync : workers::WorkerMode::kAsync;
  const workers::WorkerJobConfig job{.trainer = config,
                                     .mode = mode,
                                     .workers = spec.workers,
                                     .budget = budget,
                                     .job_id = job_id,
                                     .max_respawns = spec.max_respawns,
                                     .respawn_window_s = spec.respawn_window};
  return workers::run_worker_training(job, std::move(resume), out_dir, signals, callbacks.on_update, callbacks.log);
}

}  // namespace quadcrl::workers
