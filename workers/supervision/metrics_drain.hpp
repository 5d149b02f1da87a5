// The runner's end of the store's metrics ring: turns each worker's per-update record into
// an UpdateReport (wall clock and job-wide steps per second added), appends it to
// metrics.csv and hands it to the caller's progress callback.
//
// Used by the runner's thread only; not thread-safe. The ring itself is multi-producer
// (shm/parameter_store.hpp), so workers publish while this drains.
#pragma once

#include <chrono>
#include <cstdint>
#include <filesystem>
#include <functional>

#include "core/clock.hpp"
#include "policy/checkpoint.hpp"
#include "shm/parameter_store.hpp"
#include "workers/supervision/log_line.hpp"
#include "workers/training/training_run.hpp"

namespace quadcrl::workers {

class MetricsDrain {
 public:
  using Clock = SteadyClock;

  // `at_start`: the job's counters when this run began (a resumed job continues them) at
  // `start`. `store` and `log` must outlive the drain. Throws std::system_error when
  // metrics.csv cannot be opened.
  MetricsDrain(shm::ParameterStore& store, const std::filesystem::path& metrics_csv, const policy::TrainingCounters& at_start,
               Clock::time_point start, const LogLine& log);

  // Drains a bounded batch of records (so fast workers never keep the runner from its other
  // duties) and returns the highest update count among them, or −1 when there was none.
  std::int64_t drain(const std::function<void(const UpdateReport&)>& on_update);
  // Drains until the ring is empty: once the workers have exited, every update they counted
  // is in metrics.csv.
  void drain_all(const std::function<void(const UpdateReport&)>& on_update);
  double last_mean_return() const { return last_mean_return_; }

 private:
  UpdateReport update_report_from(const shm::MetricsRecord& record) const;

  shm::ParameterStore& store_;
  MetricsLog csv_;
  const policy::TrainingCounters at_start_;
  const Clock::time_point start_;
  const LogLine& log_;
  double last_mean_return_ = 0.0;
};

}  // namespace quadcrl::workers
