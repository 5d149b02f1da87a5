#include "workers/training/metrics_rows.hpp"

#include <cstdio>
#include <cstdlib>

namespace quadcrl::workers {

namespace {

// The line's comma-separated numbers, or nullopt unless there are exactly `count`.
std::optional<std::vector<double>> numbers_of(std::string_view line, std::size_t count) {
  std::vector<double> numbers;
  const std::string text(line);
  for (const char* at = text.c_str();;) {
    char* end = nullptr;
    const double value = std::strtod(at, &end);
    if (end == at || (*end != ',' && *end != '\0')) return std::nullopt;
    numbers.push_back(value);
    if (*end == '\0') break;
    at = end + 1;
  }
  if (numbers.size() != count) return std::nullopt;
  return numbers;
}

}  // namespace

std::vector<std::string> columns_of(std::string_view header) {
  std::vector<std::string> columns;
  for (std::size_t start = 0;;) {
    const std::size_t comma = header.find(',', start);
    columns.emplace_back(header.substr(start, comma - start));
    if (comma == std::string_view::npos) return columns;
    start = comma + 1;
  }
}

std::string format_row(const MetricsRow& r) {
  char line[512];
  std::snprintf(line, sizeof line, "%.3f,%lld,%lld,%.6g,%.4f,%.6g,%.6g,%.6g,%.1f\n", r.wall_s,
                static_cast<long long>(r.env_steps), static_cast<long long>(r.updates), r.mean_return, r.mean_episode_s, r.kl,
                r.entropy, r.value_loss, r.steps_per_s);
  return line;
}

std::string format_row(const EvalRow& r) {
  char line[512];
  std::snprintf(line, sizeof line, "%.3f,%lld,%lld,%.6g,%.6g,%.1f,%.6g\n", r.wall_s, static_cast<long long>(r.env_steps),
                static_cast<long long>(r.updates), r.mean_return, r.min_return, r.mean_steps, r.best_half_mean);
  return line;
}

std::optional<MetricsRow> parse_metrics_row(std::string_view line) {
  static const std::size_t kColumns = columns_of(kMetricsHeader).size();
  const auto v = numbers_of(line, kColumns);
  if (!v) return std::nullopt;
  const std::vector<double>& n = *v;
  return MetricsRow{n[0], static_cast<std::int64_t>(n[1]), static_cast<std::int64_t>(n[2]), n[3], n[4], n[5], n[6], n[7], n[8]};
}

std::optional<EvalRow> parse_eval_row(std::string_view line) {
  static const std::size_t kColumns = columns_of(kEvalHeader).size();
  const auto v = numbers_of(line, kColumns);
  if (!v) return std::nullopt;
  const std::vector<double>& n = *v;
  return EvalRow{n[0], static_cast<std::int64_t>(n[1]), static_cast<std::int64_t>(n[2]), n[3], n[4], n[5], n[6]};
}

std::string rows_up_to(std::string_view csv, std::int64_t updates) {
  std::string kept;
  for (std::size_t start = 0, end; (end = csv.find('\n', start)) != std::string_view::npos; start = end + 1) {
    const std::string_view line = csv.substr(start, end - start);
    std::optional<std::int64_t> row_updates;
    if (const auto metrics = parse_metrics_row(line)) row_updates = metrics->updates;
    if (const auto eval = parse_eval_row(line)) row_updates = eval->updates;
    const bool header = start == 0 && !row_updates;
    if (header || (row_updates && *row_updates <= updates)) kept.append(line).push_back('\n');
  }
  return kept;
}

}  // namespace quadcrl::workers
