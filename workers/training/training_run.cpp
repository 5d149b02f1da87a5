#include "workers/training/training_run.hpp"

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <fstream>
#include <functional>
#include <limits>
#include <memory>
#include <numeric>
#include <optional>
#include <stdexcept>
#include <string>
#include <system_error>
#include <vector>

#include "core/clock.hpp"
#include "policy/io/atomic_file.hpp"
#include "workers/evaluation/evaluation.hpp"

namespace quadcrl::workers {

namespace {

std::unique_ptr<std::FILE, int (*)(std::FILE*)> open_csv(const std::filesystem::path& path, const char* header) {
  const bool fresh = !std::filesystem::exists(path) || std::filesystem::file_size(path) == 0;
  std::unique_ptr<std::FILE, int (*)(std::FILE*)> file(std::fopen(path.c_str(), "a"), std::fclose);
  if (!file) throw std::system_error(errno, std::generic_category(), "open " + path.string());
  if (fresh) std::fprintf(file.get(), "%s\n", header);
  return file;
}

void check_written(int printed, std::FILE* file, const std::filesystem::path& path) {
  if (printed < 0 || std::fflush(file) != 0) throw std::system_error(errno, std::generic_category(), "write " + path.string());
}

// The mean of the ceil(n/2) highest returns.
double mean_of_best_half(std::vector<double> returns) {
  const std::size_t half = (returns.size() + 1) / 2;
  std::partial_sort(returns.begin(), returns.begin() + static_cast<std::ptrdiff_t>(half), returns.end(), std::greater<>());
  return std::accumulate(returns.begin(), returns.begin() + static_cast<std::ptrdiff_t>(half), 0.0) / static_cast<double>(half);
}

// The score of the policy in best.qcrl, so that a resumed run replaces it only with a better
// one: best.csv holds its eval.csv row (written after it: a crash between leaves the previous
// row, and eval.csv, written before it, has the new one), best.qcrl's counters say which
// update it is. −∞ without a readable best.qcrl or its row.
double restored_best(const std::filesystem::path& dir) {
  double best = -std::numeric_limits<double>::infinity();
  if (!std::filesystem::exists(dir / "best.qcrl")) return best;
  std::int64_t best_updates = 0;
  try {
    best_updates = policy::load_checkpoint(dir / "best.qcrl").counters.updates;
  } catch (const std::runtime_error&) {
    return best;  // damaged: the next evaluation replaces it
  }
  for (const char* name : {"best.csv", "eval.csv"}) {
    std::ifstream csv(dir / name);
    for (std::string line; std::getline(csv, line);) {
      // The header and a torn row do not parse.
      if (const std::optional<EvalRow> row = parse_eval_row(line); row && row->updates == best_updates)
        best = std::max(best, row->mean_return);
    }
  }
  return best;
}

}  // namespace

MetricsLog::MetricsLog(const std::filesystem::path& path) : path_(path), file_(open_csv(path, kMetricsHeader)) {}

void MetricsLog::append(const UpdateReport& r) {
  const MetricsRow row{r.counters.wall_s, r.counters.env_steps, r.counters.updates, r.mean_return, r.mean_episode_s,
                       r.trpo.kl,         r.trpo.entropy,       r.value_loss,       r.steps_per_s};
  check_written(std::fputs(format_row(row).c_str(), file_.get()), file_.get(), path_);
}

EvalLog::EvalLog(const std::filesystem::path& out_dir, int episodes)
    : dir_(out_dir), episodes_(episodes), file_(open_csv(out_dir / "eval.csv", kEvalHeader)), best_(restored_best(out_dir)) {}

double EvalLog::evaluate(const policy::Checkpoint& checkpoint, const std::string& task, const sim::EnvOptions& env) {
  return record(checkpoint, measure(checkpoint, task, env));
}

EvalSummary EvalLog::measure(const policy::Checkpoint& checkpoint, const std::string& task, const sim::EnvOptions& env) const {
  const auto outcomes = evaluate_episodes(checkpoint, task, env, episodes_, kFirstSeed);
  EvalSummary s{0.0, std::numeric_limits<double>::infinity(), 0.0, 0.0};
  std::vector<double> returns;
  for (const EpisodeOutcome& o : outcomes) {
    s.mean_return += o.episode_return / static_cast<double>(outcomes.size());
    s.mean_steps += static_cast<double>(o.steps) / static_cast<double>(outcomes.size());
    s.min_return = std::min(s.min_return, o.episode_return);
    returns.push_back(o.episode_return);
  }
  s.best_half_mean = mean_of_best_half(std::move(returns));
  return s;
}

double EvalLog::record(const policy::Checkpoint& checkpoint, const EvalSummary& s) {
  const policy::TrainingCounters& c = checkpoint.counters;
  const EvalRow row{c.wall_s, c.env_steps, c.updates, s.mean_return, s.min_return, s.mean_steps, s.best_half_mean};
  check_written(std::fputs(format_row(row).c_str(), file_.get()), file_.get(), dir_ / "eval.csv");
  if (s.mean_return > best_) {
    best_ = s.mean_return;
    policy::save_checkpoint(dir_ / "best.qcrl", checkpoint, 1);
    // Its score where a resume that drops eval.csv's later rows (trim_logs_to) leaves it.
    policy::write_file_atomically(dir_ / "best.csv", std::string(kEvalHeader) + "\n" + format_row(row));
  }
  return s.mean_return;
}

void trim_logs_to(const std::filesystem::path& out_dir, std::int64_t updates) {
  for (const char* name : {"metrics.csv", "eval.csv"}) {
    const std::filesystem::path path = out_dir / name;
    std::ifstream in(path, std::ios::binary);
    if (!in) continue;
    const std::string text((std::istreambuf_iterator<char>(in)), {});
    if (const std::string kept = rows_up_to(text, updates); kept != text) policy::write_file_atomically(path, kept);
  }
}

RunResult run_training(SerialTrainer& trainer, const RunBudget& budget, const std::filesystem::path& out_dir, RunSignals& signals,
                       const std::function<void(const UpdateReport&)>& on_update) {
  std::filesystem::create_directories(out_dir);
  MetricsLog metrics(out_dir / "metrics.csv");
  std::optional<EvalLog> evals;
  if (budget.eval_every > 0) evals.emplace(out_dir, budget.eval_episodes);
  RunResult result;
  result.checkpoint = out_dir / "checkpoint.qcrl";
  const auto start = std::chrono::steady_clock::now();
  auto out_of_time = [&] { return budget.max_seconds > 0 && seconds_since(start) >= budget.max_seconds; };
  while (trainer.counters().env_steps < budget.max_steps && !out_of_time() && !signals.stop.load()) {
    const UpdateReport report = trainer.iterate();
    metrics.append(report);
    result.last_mean_return = report.mean_return;
    if ((budget.checkpoint_every > 0 && report.counters.updates % budget.checkpoint_every == 0) ||
        signals.checkpoint_now.exchange(false))
      policy::save_checkpoint(result.checkpoint, trainer.checkpoint(), budget.keep_checkpoints);
    if (evals && report.counters.updates % budget.eval_every == 0)
      evals->evaluate(trainer.checkpoint(), trainer.config().task, trainer.config().env);
    if (on_update) on_update(report);
  }
  if (evals) result.best_eval_return = evals->best();
  result.stopped = signals.stop.load();
  policy::save_checkpoint(result.checkpoint, trainer.checkpoint(), budget.keep_checkpoints);
  result.counters = trainer.counters();
  return result;
}

}  // namespace quadcrl::workers
