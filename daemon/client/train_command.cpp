#include "daemon/client/train_command.hpp"

#include <atomic>
#include <csignal>
#include <cstdio>
#include <ctime>
#include <stdexcept>

#include "daemon/client/progress.hpp"
#include "workers/jobs/training_job.hpp"
#include "workers/mpi_world.hpp"
#include "policy/checkpoint.hpp"

namespace quadcrl::daemon {

namespace {

workers::RunSignals g_signals;

// The handler only raises the flag; the run finishes its update and checkpoints.
extern "C" void request_stop(int) { g_signals.stop.store(true); }

void install_stop_handlers() {
  struct sigaction action {};
  action.sa_handler = request_stop;
  sigemptyset(&action.sa_mask);
  sigaction(SIGINT, &action, nullptr);
  sigaction(SIGTERM, &action, nullptr);
}

// Runs the job; under mpirun as one rank of `world`, of which only rank 0 reports (the
// others' lines in the log are prefixed with their rank).
int run_job(const workers::JobSpec& spec, const std::string& out, const workers::MpiWorld& world) {
  if (world.rank != 0) {
    install_stop_handlers();
    const std::string rank = "rank " + std::to_string(world.rank) + ": ";
    workers::run_training_job(spec, out, g_signals,
                              {nullptr, [&](const std::string& line) { std::fprintf(stderr, "quadcrl train: %s%s\n", rank.c_str(), line.c_str()); }},
                              "", world);
    return 0;
  }
  const std::int64_t start_steps = spec.resume.empty() ? 0 : policy::load_checkpoint(spec.resume).counters.env_steps;
  install_stop_handlers();
  std::string mode = spec.mode == "serial" ? "serial" : spec.mode + ", " + std::to_string(spec.workers) + " workers";
  if (world.distributed()) mode += " on each of " + std::to_string(world.size) + " ranks";
  std::fprintf(stderr, "quadcrl train: task %s, %s policy, %s, seed %lld, batch %lld steps, budget %lld steps%s → %s\n",
               spec.env.task.c_str(), spec.policy.c_str(), mode.c_str(), static_cast<long long>(spec.seed),
               static_cast<long long>(spec.batch_steps), static_cast<long long>(spec.max_steps),
               spec.max_seconds > 0 ? (" or " + std::to_string(static_cast<int>(spec.max_seconds)) + " s").c_str() : "",
               out.c_str());
  ProgressBar progress(spec.max_steps, start_steps, spec.max_seconds);
  const workers::JobCallbacks callbacks{[&](const workers::UpdateReport& r) { progress.update(r); },
                               [&](const std::string& line) {
                                 progress.finish();
                                 std::fprintf(stderr, "quadcrl train: %s\n", line.c_str());
                               }};
  const workers::RunResult result = workers::run_training_job(spec, out, g_signals, callbacks, "", world);
  progress.finish();
  std::printf("%s after %lld env steps, %lld updates, %.1f s; last mean return %.4f\ncheckpoint: %s\nmetrics: %s/metrics.csv\n",
              result.stopped ? "stopped" : "finished", static_cast<long long>(result.counters.env_steps),
              static_cast<long long>(result.counters.updates), result.counters.wall_s, result.last_mean_return,
              result.checkpoint.c_str(), out.c_str());
  if (spec.eval_every > 0)
    std::printf("best evaluated policy (mean return %.4f over %d episodes): %s/best.qcrl, history: %s/eval.csv\n",
                result.best_eval_return, spec.eval_episodes, out.c_str(), out.c_str());
  return 0;
}

// A rank that fails ends every rank of its mpirun (they would wait for it), its error printed first.
int run_train(const workers::JobSpec& spec, const std::string& out) {
  const workers::MpiSession mpi;
  if (!mpi.world().distributed()) return run_job(spec, out, mpi.world());
  try {
    return run_job(spec, out, mpi.world());
  } catch (const std::exception& e) {
    std::fprintf(stderr, "quadcrl train: rank %d of %d: %s; ending every rank\n", mpi.world().rank, mpi.world().size, e.what());
    std::fflush(stderr);
    mpi.abort(1);
  }
}

// results/train/<date>_<time>: a fresh folder for every run (metrics.csv and eval.csv are
// appended to, so a fixed default would mix runs), under the git-ignored results/ the
// scripts write to.
std::string default_out_dir() {
  const std::time_t now = std::time(nullptr);
  char stamp[32];
  std::strftime(stamp, sizeof stamp, "%Y-%m-%d_%H%M%S", std::localtime(&now));
  return std::string("results/train/") + stamp;
}

}  // namespace

void add_train_command(CLI::App& app) {
  auto spec = std::make_shared<workers::JobSpec>();
  auto out = std::make_shared<std::string>();
  CLI::App* c = app.add_subcommand("train", "Train a policy with TRPO + GAE (serially, or with forked sync/async workers)");
  workers::add_job_options(*c, *spec);
  c->add_option("--out", *out, "Output folder (checkpoint.qcrl, metrics.csv); default: results/train/DATE_TIME");
  c->callback([spec, out] {
    if (out->empty()) *out = default_out_dir();
    const int code = run_train(*spec, *out);
    if (code != 0) throw CLI::RuntimeError(code);
  });
}

}  // namespace quadcrl::daemon
