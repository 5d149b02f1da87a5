#include "daemon/train_command.hpp"

#include <atomic>
#include <csignal>
#include <cstdio>
#include <stdexcept>

#include "daemon/env_options.hpp"
#include "daemon/progress.hpp"
#include "workers/job_runner.hpp"
#include "workers/training_run.hpp"

namespace quadcrl::daemon {

namespace {

std::atomic<bool> g_stop{false};

// The handler only raises the flag; the run finishes its update and checkpoints.
extern "C" void request_stop(int) { g_stop.store(true); }

struct TrainOptions {
  EnvCliOptions env;
  std::string mode = "serial";
  int workers = 2;
  std::string policy = "lstm";
  std::uint64_t seed = 1;
  std::int64_t batch_steps = 5000;
  std::int64_t max_steps = 1'000'000;
  double max_seconds = 0.0;
  int envs = 8;
  int checkpoint_every = 10;
  int eval_every = 0;
  int eval_episodes = 5;
  double max_kl = 0.01;
  int fisher_subsample = 5;
  int value_iterations = 20;
  int bptt_truncation = 0;
  std::string out = "runs/train";
  std::string resume;
};

void install_stop_handlers() {
  struct sigaction action {};
  action.sa_handler = request_stop;
  sigemptyset(&action.sa_mask);
  sigaction(SIGINT, &action, nullptr);
  sigaction(SIGTERM, &action, nullptr);
}

int run_train(const TrainOptions& o) {
  if (o.mode != "serial" && o.mode != "sync" && o.mode != "async")
    throw std::invalid_argument("--mode " + o.mode + ": expected serial, sync or async");
  workers::TrainerConfig config;
  config.task = o.env.task;
  config.env = o.env.to_env_options();
  config.network = policy::parse_trunk(o.policy);
  config.seed = o.seed;
  config.batch_steps = o.batch_steps;
  config.envs = o.envs;
  config.trpo.max_kl = o.max_kl;
  config.trpo.fisher_subsample = o.fisher_subsample;
  config.value_fit.max_iterations = o.value_iterations;
  config.trpo.bptt_truncation = config.value_fit.bptt_truncation = o.bptt_truncation;
  std::optional<policy::Checkpoint> resume;
  if (!o.resume.empty()) resume = policy::load_checkpoint(o.resume);
  const std::int64_t start_steps = resume ? resume->counters.env_steps : 0;
  const workers::RunBudget budget{o.max_steps, o.max_seconds, o.checkpoint_every, o.eval_every, o.eval_episodes};

  install_stop_handlers();
  const std::string mode = o.mode == "serial" ? "serial" : o.mode + ", " + std::to_string(o.workers) + " workers";
  std::fprintf(stderr, "quadcrl train: task %s, %s policy, %s, seed %llu, batch %lld steps, budget %lld steps%s → %s\n",
               o.env.task.c_str(), o.policy.c_str(), mode.c_str(), static_cast<unsigned long long>(o.seed),
               static_cast<long long>(o.batch_steps), static_cast<long long>(o.max_steps),
               o.max_seconds > 0 ? (" or " + std::to_string(static_cast<int>(o.max_seconds)) + " s").c_str() : "",
               o.out.c_str());
  ProgressBar progress(o.max_steps, start_steps, o.max_seconds);
  const auto on_update = [&](const workers::UpdateReport& r) { progress.update(r); };
  workers::RunResult result;
  if (o.mode != "serial") {
    const auto worker_mode = o.mode == "sync" ? workers::WorkerMode::kSync : workers::WorkerMode::kAsync;
    const workers::WorkerJobConfig job{config, worker_mode, o.workers, budget, "", 3, 600.0};
    result = workers::run_worker_training(job, std::move(resume), o.out, g_stop, on_update, [&](const std::string& line) {
      progress.finish();
      std::fprintf(stderr, "quadcrl train: %s\n", line.c_str());
    });
  } else {
    workers::SerialTrainer trainer(config, std::move(resume));
    result = workers::run_training(trainer, budget, o.out, g_stop, on_update);
  }
  progress.finish();
  std::printf("%s after %lld env steps, %lld updates, %.1f s; last mean return %.4f\ncheckpoint: %s\nmetrics: %s/metrics.csv\n",
              result.stopped ? "stopped" : "finished", static_cast<long long>(result.counters.env_steps),
              static_cast<long long>(result.counters.updates), result.counters.wall_s, result.last_mean_return,
              result.checkpoint.c_str(), o.out.c_str());
  if (o.eval_every > 0)
    std::printf("best evaluated policy (mean return %.4f over %d episodes): %s/best.qcrl, history: %s/eval.csv\n",
                result.best_eval_return, o.eval_episodes, o.out.c_str(), o.out.c_str());
  return 0;
}

}  // namespace

void add_train_command(CLI::App& app) {
  auto o = std::make_shared<TrainOptions>();
  CLI::App* c = app.add_subcommand("train", "Train a policy with TRPO + GAE in this process");
  add_env_options(*c, o->env, "hover | pole | pole-free | cartpole");
  c->add_option("--mode", o->mode, "serial | sync (forked workers computing one update data-parallel) | async (forked workers sharing θ, φ HOGWILD-style)")->capture_default_str();
  c->add_option("--workers", o->workers, "Rollout worker processes (sync, async)")->capture_default_str()->check(CLI::Range(1, 256));
  c->add_option("--policy", o->policy, "lstm (the thesis's dense 128 → LSTM 128) | mlp (64-64)")->capture_default_str();
  c->add_option("--seed", o->seed, "Seed of the parameters and the environments")->capture_default_str();
  c->add_option("--batch-steps", o->batch_steps, "Env steps per update (whole episodes are kept)")
      ->capture_default_str()->check(CLI::Range(1, 10'000'000));
  c->add_option("--max-steps", o->max_steps, "Budget in env steps (counted across resumes)")
      ->capture_default_str()->check(CLI::Range(std::int64_t{1}, std::int64_t{1} << 40));
  c->add_option("--max-seconds", o->max_seconds, "Budget in wall-clock seconds (0: none)")->check(CLI::NonNegativeNumber);
  c->add_option("--envs", o->envs, "Environments stepped together")->capture_default_str()->check(CLI::Range(1, 1024));
  c->add_option("--checkpoint-every", o->checkpoint_every, "Updates between checkpoints")
      ->capture_default_str()->check(CLI::Range(1, 1'000'000));
  c->add_option("--eval-every", o->eval_every, "Evaluate the mean-action policy every N updates (eval.csv, best.qcrl)")
      ->check(CLI::Range(0, 1'000'000));
  c->add_option("--eval-episodes", o->eval_episodes, "Episodes per evaluation")->capture_default_str()->check(CLI::Range(1, 1000));
  c->add_option("--max-kl", o->max_kl, "TRPO step size δ")->capture_default_str()->check(CLI::Range(1e-6, 0.5));
  c->add_option("--fisher-subsample", o->fisher_subsample, "Fisher-vector products on every k-th sequence")
      ->capture_default_str()->check(CLI::Range(1, 1000));
  c->add_option("--value-iterations", o->value_iterations, "L-BFGS iterations per value fit")
      ->capture_default_str()->check(CLI::Range(1, 10000));
  c->add_option("--bptt-truncation", o->bptt_truncation, "Truncate backpropagation through time every N steps (0: whole episodes)")
      ->capture_default_str()->check(CLI::Range(0, 1'000'000));
  c->add_option("--out", o->out, "Output folder (checkpoint.qcrl, metrics.csv)")->capture_default_str();
  c->add_option("--resume", o->resume, "Continue from this checkpoint");
  c->callback([o] {
    const int code = run_train(*o);
    if (code != 0) throw CLI::RuntimeError(code);
  });
}

}  // namespace quadcrl::daemon
