#include "workers/supervision/metrics_drain.hpp"

#include <algorithm>
#include <string>

#include "core/clock.hpp"

namespace quadcrl::workers {

MetricsDrain::MetricsDrain(shm::ParameterStore& store, const std::filesystem::path& metrics_csv,
                           const policy::TrainingCounters& at_start, Clock::time_point start, const LogLine& log)
    : store_(store), csv_(metrics_csv), at_start_(at_start), start_(start), log_(log) {}

std::int64_t MetricsDrain::drain(const std::function<void(const UpdateReport&)>& on_update) {
  shm::MetricsRecord record;
  std::int64_t dropped = 0, updates = -1;
  for (int k = 0; k < 1024 && store_.drain_one(record, dropped); ++k) {
    const UpdateReport r = update_report_from(record);
    csv_.append(r);
    last_mean_return_ = r.mean_return;
    updates = std::max(updates, r.counters.updates);
    if (on_update) on_update(r);
  }
  if (dropped > 0) log_("metrics: " + std::to_string(dropped) + " records were overwritten before they were read");
  return updates;
}

void MetricsDrain::drain_all(const std::function<void(const UpdateReport&)>& on_update) {
  while (drain(on_update) >= 0) {
  }
}

UpdateReport MetricsDrain::update_report_from(const shm::MetricsRecord& m) const {
  UpdateReport r;
  const double elapsed = seconds_since(start_);
  r.counters = {m.env_steps, m.updates, 0, at_start_.wall_s + elapsed};
  r.mean_return = m.mean_return;
  r.mean_episode_s = m.mean_episode_s;
  r.trpo.kl = m.kl;
  r.trpo.entropy = m.entropy;
  r.value_loss = m.value_loss;
  r.batch_steps = static_cast<std::int64_t>(m.batch_steps);
  r.steps_per_s = static_cast<double>(m.env_steps - at_start_.env_steps) / std::max(elapsed, 1e-9);  // all workers
  return r;
}

}  // namespace quadcrl::workers
