#include "workers/training_run.hpp"

#include <chrono>
#include <cstdio>
#include <memory>
#include <system_error>

namespace quadcrl::workers {

namespace {

struct FileCloser {
  void operator()(std::FILE* f) const { std::fclose(f); }
};

std::unique_ptr<std::FILE, FileCloser> open_metrics(const std::filesystem::path& path) {
  const bool fresh = !std::filesystem::exists(path) || std::filesystem::file_size(path) == 0;
  std::unique_ptr<std::FILE, FileCloser> file(std::fopen(path.c_str(), "a"));
  if (!file) throw std::system_error(errno, std::generic_category(), "open " + path.string());
  if (fresh) std::fprintf(file.get(), "%s\n", kMetricsHeader);
  return file;
}

void append_row(std::FILE* file, const UpdateReport& r, const std::filesystem::path& path) {
  const int n = std::fprintf(file, "%.3f,%lld,%lld,%.6g,%.4f,%.6g,%.6g,%.6g,%.1f\n", r.counters.wall_s,
                             static_cast<long long>(r.counters.env_steps), static_cast<long long>(r.counters.updates),
                             r.mean_return, r.mean_episode_s, r.trpo.kl, r.trpo.entropy, r.value_loss, r.steps_per_s);
  if (n < 0 || std::fflush(file) != 0) throw std::system_error(errno, std::generic_category(), "write " + path.string());
}

}  // namespace

RunResult run_training(SerialTrainer& trainer, const RunBudget& budget, const std::filesystem::path& out_dir,
                       const std::atomic<bool>& stop, const std::function<void(const UpdateReport&)>& on_update) {
  std::filesystem::create_directories(out_dir);
  const auto metrics_path = out_dir / "metrics.csv";
  const auto metrics = open_metrics(metrics_path);
  RunResult result;
  result.checkpoint = out_dir / "checkpoint.qcrl";
  const auto start = std::chrono::steady_clock::now();
  auto out_of_time = [&] {
    return budget.max_seconds > 0 &&
           std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count() >= budget.max_seconds;
  };
  while (trainer.counters().env_steps < budget.max_steps && !out_of_time() && !stop.load()) {
    const UpdateReport report = trainer.iterate();
    append_row(metrics.get(), report, metrics_path);
    result.last_mean_return = report.mean_return;
    if (budget.checkpoint_every > 0 && report.counters.updates % budget.checkpoint_every == 0)
      policy::save_checkpoint(result.checkpoint, trainer.checkpoint());
    if (on_update) on_update(report);
  }
  result.stopped = stop.load();
  policy::save_checkpoint(result.checkpoint, trainer.checkpoint());
  result.counters = trainer.counters();
  return result;
}

}  // namespace quadcrl::workers
