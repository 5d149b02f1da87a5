// The rows of a run's metrics.csv (one per update) and eval.csv (one per evaluation): their
// columns listed once, written by the training run (workers/training/training_run.hpp) and
// read by quadcrld (status, watch, metrics) and the client. Pure functions; thread-safe.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace quadcrl::workers {

struct MetricsRow {
  double wall_s = 0.0;                               // the run's training time when the update was counted
  std::int64_t env_steps = 0, updates = 0;           // the job's, after the update
  double mean_return = 0.0, mean_episode_s = 0.0;    // of the batch's episodes
  double kl = 0.0, entropy = 0.0, value_loss = 0.0;  // the update's
  double steps_per_s = 0.0;                          // the job's environment steps per second of wall clock
};

// eval_best_half_mean averages the better half of the episodes' returns: the thesis's
// measure (§4.6.3, "the five best runs").
struct EvalRow {
  double wall_s = 0.0;
  std::int64_t env_steps = 0, updates = 0;  // of the checkpoint evaluated
  double mean_return = 0.0, min_return = 0.0, mean_steps = 0.0, best_half_mean = 0.0;
};

// The header lines, column names in order.
inline constexpr const char* kMetricsHeader =
    "wall_s,env_steps,updates,mean_return,mean_episode_s,kl,entropy,value_loss,steps_per_s";
inline constexpr const char* kEvalHeader =
    "wall_s,env_steps,updates,eval_mean_return,eval_min_return,eval_mean_steps,eval_best_half_mean";

// The column names of a header.
std::vector<std::string> columns_of(std::string_view header);

// One line, its newline included.
std::string format_row(const MetricsRow& row);
std::string format_row(const EvalRow& row);

// A line (without its newline) as a row; nullopt for the header, a torn or short line, or
// one with a field that is no number.
std::optional<MetricsRow> parse_metrics_row(std::string_view line);
std::optional<EvalRow> parse_eval_row(std::string_view line);

// A metrics.csv's or eval.csv's text without the rows past `updates` (what a run resumed from
// a checkpoint of that update logs again), nor torn or foreign lines; the header stays.
std::string rows_up_to(std::string_view csv, std::int64_t updates);

}  // namespace quadcrl::workers
