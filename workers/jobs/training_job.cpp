#include "workers/jobs/training_job.hpp"

#include "policy/checkpoint.hpp"
#include "workers/demos/warm_start.hpp"
#include "workers/jobs/spec_fields.hpp"
#include "workers/training/training_run.hpp"

namespace quadcrl::workers {

namespace {

// A resumed run keeps the checkpoint's size; one given (not 0) must agree with it.
int resumed_size(const char* field, int given, int saved) {
  if (given != 0 && given != saved)
    throw FieldError(field, std::to_string(given) + " differs from the resumed checkpoint's " + std::to_string(saved) +
                                " (leave it 0 to resume)");
  return saved;
}

// The architecture and normalisation of a resumed run are the checkpoint's: what the spec
// leaves to the default ("auto", 0) is taken from it, what it gives must agree.
void adopt_checkpoint(const JobSpec& s, const policy::Checkpoint& saved, TrainerConfig& c) {
  if (s.policy != "auto" && c.network != saved.policy.trunk)
    throw FieldError("policy", "'" + s.policy + "' differs from the resumed checkpoint's '" +
                                   policy::trunk_name(saved.policy.trunk) + "' (leave it auto to resume)");
  c.network = saved.policy.trunk;
  c.initial_sigma = saved.policy.initial_sigma;
  c.policy_sizes = {resumed_size("policy_hidden", s.policy_hidden, saved.policy.hidden_size),
                    resumed_size("policy_trunk", s.policy_trunk, saved.policy.trunk_size)};
  if (c.value_network && *c.value_network != saved.value.trunk)
    throw FieldError("value_network", "'" + s.value_network + "' differs from the resumed checkpoint's '" +
                                          policy::trunk_name(saved.value.trunk) + "' (leave it auto to resume)");
  c.value_network = saved.value.trunk;
  c.value_sizes = {resumed_size("value_hidden", s.value_hidden, saved.value.hidden_size),
                   resumed_size("value_trunk", s.value_trunk, saved.value.trunk_size)};
  if (saved.counters.updates == 0) return;  // no batch seen: nothing tells whether it normalised
  // A run that normalises has merged every batch's observations; one that does not, none.
  const bool normalised = saved.normalizer.count() > 0;
  if (s.normalize_observations != "auto" && (s.normalize_observations == "on") != normalised)
    throw FieldError("normalize_observations", "'" + s.normalize_observations + "' but the resumed checkpoint was trained " +
                                                   (normalised ? "with" : "without") + " it (leave it auto to resume)");
  c.normalize_observations = normalised;
}

// A warm start trains on raw observations unless normalize_observations is given: a running
// normaliser started from the demonstrations moves under the clone, which falls apart in its
// first update, and the demonstrations' normaliser kept fixed puts exploration many σ out (their
// attitude rates are narrow); docs/soiam.md, "Warm start from demonstrations", has the runs.
bool raw_observations_for_warm_start(const JobSpec& s) { return !s.warm_start.empty() && s.normalize_observations == "auto"; }

// The fresh run's warm start from demonstrations, as a checkpoint with no updates to resume from.
policy::Checkpoint warm_started(const JobSpec& spec, const TrainerConfig& config, const JobCallbacks& callbacks) {
  WarmStartReport report;
  try {
    policy::Checkpoint c = warm_start_checkpoint(config, spec.warm_start, &report);
    if (callbacks.log) callbacks.log(report.summary());
    return c;
  } catch (const std::invalid_argument& e) {
    throw FieldError("warm_start", e.what());
  }
}

}  // namespace

TrainerConfig trainer_config(const JobSpec& s, const policy::Checkpoint* resume) {
  TrainerConfig c;
  c.task = s.env.task;
  c.env = s.env.to_env_options();
  if (s.policy != "auto") c.network = policy::parse_trunk(s.policy);
  c.policy_sizes = {s.policy_hidden, s.policy_trunk};
  if (s.value_network != "auto") c.value_network = policy::parse_trunk(s.value_network);
  c.value_sizes = {s.value_hidden, s.value_trunk};
  c.initial_sigma = s.initial_sigma;
  c.seed = static_cast<std::uint64_t>(s.seed);
  c.batch_steps = s.batch_steps;
  c.envs = s.envs;
  c.rollout_threads = s.rollout_threads;
  c.gae = {.gamma = s.gamma, .lambda = s.lambda};
  c.reward_scale = s.reward_scale;
  c.normalize_observations = s.normalize_observations != "off";
  c.trpo.max_kl = s.max_kl;
  c.trpo.cg_iterations = s.cg_iterations;
  c.trpo.cg_damping = s.cg_damping;
  c.trpo.line_search_steps = s.line_search_steps;
  c.trpo.backtrack_ratio = s.backtrack_ratio;
  c.trpo.fisher_subsample = s.fisher_subsample;
  c.lambda_returns = s.value_targets == "lambda";
  c.value_fit.max_iterations = s.value_iterations;
  c.value_fit.window = s.value_window;
  c.value_fit.subsample = s.value_subsample;
  c.value_fit.relative_decrease = s.value_relative_decrease;
  c.trpo.bptt_truncation = c.value_fit.bptt_truncation = s.bptt_truncation;
  if (resume) adopt_checkpoint(s, *resume, c);
  if (!resume && raw_observations_for_warm_start(s)) c.normalize_observations = false;  // resuming: as trained
  return c;
}

workers::RunResult run_training_job(const JobSpec& spec, const std::filesystem::path& out_dir, workers::RunSignals& signals,
                                    const JobCallbacks& callbacks, const std::string& job_id, const MpiWorld& world) {
  std::optional<policy::Checkpoint> resume;
  if (!spec.resume.empty()) resume = policy::load_checkpoint(spec.resume);
  if (resume && world.rank == 0) trim_logs_to(out_dir, resume->counters.updates);
  const workers::TrainerConfig config = trainer_config(spec, resume ? &*resume : nullptr);
  // A resumed run (a daemon's restarted job too) is past its warm start.
  if (!resume && !spec.warm_start.empty()) resume = warm_started(spec, config, callbacks);
  const workers::RunBudget budget{spec.max_steps,        spec.max_seconds, spec.checkpoint_every,
                                  spec.keep_checkpoints, spec.eval_every,  spec.eval_episodes};
  if (spec.mode == "serial") {
    if (world.distributed()) throw FieldError("mode", "serial runs in one process; under mpirun use sync or async");
    workers::SerialTrainer trainer(config, std::move(resume));
    return workers::run_training(trainer, budget, out_dir, signals, callbacks.on_update);
  }
  const auto mode = spec.mode == "sync" ? workers::WorkerMode::kSync : workers::WorkerMode::kAsync;
  const workers::WorkerJobConfig job{.trainer = config,
                                     .mode = mode,
                                     .workers = spec.workers,
                                     .budget = budget,
                                     .async_update = {parse_async_update(spec.async_update), spec.async_max_staleness},
                                     .job_id = job_id,
                                     .max_respawns = spec.max_respawns,
                                     .respawn_window_s = spec.respawn_window,
                                     .heartbeat_timeout_s = spec.heartbeat_timeout,
                                     .world = world};
  return workers::run_worker_training(job, std::move(resume), out_dir, signals, callbacks.on_update, callbacks.log);
}

}  // namespace quadcrl::workers
