#include "daemon/client/train_command.hpp"

#include <atomic>
#include <cerrno>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <optional>
#include <stdexcept>

#include "daemon/client/progress.hpp"
#include "policy/checkpoint.hpp"
#include "policy/io/atomic_file.hpp"
#include "workers/jobs/command_options.hpp"
#include "workers/jobs/field_error.hpp"
#include "workers/jobs/hosts.hpp"
#include "workers/jobs/training_job.hpp"
#include "workers/mpi/mpi_world.hpp"

namespace quadcrl::daemon {

namespace {

workers::RunSignals g_signals;

// The handlers only raise flags; the run finishes its update and checkpoints.
extern "C" void request_stop(int) { g_signals.stop.store(true); }
extern "C" void request_checkpoint(int) { g_signals.checkpoint_now.store(true); }

// SIGUSR2 stops too, and SIGUSR1 asks for a checkpoint, because those two are what mpirun
// forwards to every rank (its SIGTERM kills them after a grace period too short for a final
// checkpoint): quadcrld's job process stops a job on several hosts with SIGUSR2.
void install_signal_handlers() {
  struct sigaction action {};
  action.sa_handler = request_stop;
  sigemptyset(&action.sa_mask);
  sigaction(SIGINT, &action, nullptr);
  sigaction(SIGTERM, &action, nullptr);
  sigaction(SIGUSR2, &action, nullptr);
  action.sa_handler = request_checkpoint;
  sigaction(SIGUSR1, &action, nullptr);
}

// Runs the job; under mpirun as one rank of `world`, of which only rank 0 reports (the
// others' lines in the log are prefixed with their rank).
int run_job(const workers::JobSpec& spec, const std::string& out, const std::string& result_file,
            const workers::MpiWorld& world) {
  install_signal_handlers();
  if (world.rank != 0) {
    const std::string rank = "rank " + std::to_string(world.rank) + ": ";
    workers::run_training_job(
        spec, out, g_signals,
        {nullptr, [&](const std::string& line) { std::fprintf(stderr, "quadcrl train: %s%s\n", rank.c_str(), line.c_str()); }},
        "", world);
    return 0;
  }
  std::optional<policy::Checkpoint> resumed;
  if (!spec.resume.empty()) resumed = policy::load_checkpoint(spec.resume);
  const std::int64_t start_steps = resumed ? resumed->counters.env_steps : 0;
  // The policy as trained: a kind that differs from the resumed checkpoint's is refused here.
  const std::string kind = policy::trunk_name(workers::trainer_config(spec, resumed ? &*resumed : nullptr).network);
  std::string mode = spec.mode == "serial" ? "serial" : spec.mode + ", " + std::to_string(spec.workers) + " workers";
  if (world.distributed()) mode += " on each of " + std::to_string(world.size) + " ranks";
  std::fprintf(stderr, "quadcrl train: task %s, %s policy, %s, seed %lld, batch %lld steps, budget %lld steps%s → %s\n",
               spec.env.task.c_str(), kind.c_str(), mode.c_str(), static_cast<long long>(spec.seed),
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
  if (!result_file.empty()) workers::write_run_result(result_file, result);
  return 0;
}

// A rank that fails ends every rank of its mpirun (they would wait for it), its error printed first.
int run_train(const workers::JobSpec& spec, const std::string& out, const std::string& result_file) {
  const workers::MpiSession mpi;
  if (!mpi.world().distributed()) return run_job(spec, out, result_file, mpi.world());
  try {
    return run_job(spec, out, result_file, mpi.world());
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

// The job of `--spec FILE`, strictly read as quadcrld reads a submitted spec; the command line
// may then give only --out and --result.
workers::JobSpec spec_of_file(const CLI::App& command, const std::string& file) {
  for (const CLI::Option* o : command.get_options())
    if (o->count() > 0 && o->get_name() != "--spec" && o->get_name() != "--out" && o->get_name() != "--result")
      throw CLI::ValidationError(o->get_name(), "cannot be given with --spec, which holds the whole job");
  std::ifstream in(file);
  if (!in) throw CLI::ValidationError("--spec", "cannot read " + file);
  try {
    return workers::job_spec_from_json(nlohmann::json::parse(in));
  } catch (const nlohmann::json::exception& e) {
    throw CLI::ValidationError("--spec", file + " is not JSON: " + e.what());
  } catch (const workers::FieldError& e) {
    throw CLI::ValidationError("--spec", file + ": " + e.what());
  }
}

// `--hosts`/`--hostfile`: the job becomes `mpirun … quadcrl train --spec OUT/mpi-spec.json`,
// one rank on each host; mpirun's own options need mpirun on the command line (docs/scaling.md).
[[noreturn]] void exec_mpirun(const workers::JobSpec& spec, const std::filesystem::path& out, const std::string& result_file) {
  const std::vector<std::string> hosts = workers::rank_hosts(spec);
  std::filesystem::create_directories(out);
  const std::filesystem::path spec_file = std::filesystem::absolute(out / "mpi-spec.json");
  policy::write_file_atomically(spec_file, workers::to_json(workers::rank_spec(spec)).dump(1) + "\n");
  workers::MpirunLauncher launcher;
  launcher.program = std::filesystem::read_symlink("/proc/self/exe");
  std::fprintf(stderr, "quadcrl train: on %zu hosts through mpirun\n", hosts.size());
  workers::exec_command(workers::mpirun_command(launcher, hosts, spec_file, std::filesystem::absolute(out),
                                                result_file.empty() ? "" : std::filesystem::absolute(result_file)));
  throw std::runtime_error("cannot run mpirun: " + std::string(std::strerror(errno)) +
                           " (install openmpi-bin, or run mpirun yourself)");
}

}  // namespace

void add_train_command(CLI::App& app) {
  auto spec = std::make_shared<workers::JobSpec>();
  auto out = std::make_shared<std::string>();
  auto spec_file = std::make_shared<std::string>();
  auto result_file = std::make_shared<std::string>();
  CLI::App* c = app.add_subcommand("train", "Train a policy with TRPO + GAE (serially, or with forked sync/async workers)");
  workers::add_job_options(*c, *spec);
  c->add_option("--out", *out, "Output folder (checkpoint.qcrl, metrics.csv); default: results/train/DATE_TIME");
  c->add_option("--spec", *spec_file, "Read the whole job from this JSON job spec (docs/protocol.md), as quadcrld does");
  c->add_option("--result", *result_file, "At the end write the run's result here as JSON (stopped, counters)");
  c->callback([c, spec, out, spec_file, result_file] {
    if (!spec_file->empty()) *spec = spec_of_file(*c, *spec_file);
    if (out->empty()) *out = default_out_dir();
    if (!spec->hosts.empty() || !spec->hostfile.empty()) exec_mpirun(*spec, *out, *result_file);
    const int code = run_train(*spec, *out, *result_file);
    if (code != 0) throw CLI::RuntimeError(code);
  });
}

}  // namespace quadcrl::daemon
