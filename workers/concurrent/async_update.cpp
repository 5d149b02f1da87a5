#include "workers/concurrent/async_update.hpp"

#include "faults/crash_point.hpp"
#include "workers/concurrent/worker_process.hpp"

namespace quadcrl::workers {

namespace {

// delta = scale · (end − start), element-wise.
void scaled_change(std::span<const float> end, std::span<const float> start, float scale, std::span<float> delta) {
  for (std::size_t i = 0; i < delta.size(); ++i) delta[i] = scale * (end[i] - start[i]);
}

bool too_stale(shm::ParameterStore& store, const AsyncUpdateRule& rule, std::int64_t start_version) {
  return rule.max_staleness > 0 && store.version().load() - start_version > rule.max_staleness;
}

}  // namespace

policy::TrpoConfig worker_trpo_config(const policy::TrpoConfig& job, const AsyncUpdateRule& rule, int workers) {
  policy::TrpoConfig c = job;
  if (rule.update == AsyncUpdate::kSplitKl) c.max_kl = job.max_kl / workers;
  return c;
}

bool apply_async_update(shm::ParameterStore& store, const AsyncUpdateRule& rule, int workers, const LocalUpdate& local,
                        UpdateScratch scratch) {
  if (too_stale(store, rule, local.start_version)) return false;
  const float scale = rule.update == AsyncUpdate::kScaled ? 1.0f / static_cast<float>(workers) : 1.0f;
  scaled_change(local.theta_end, local.theta_start, scale, scratch.theta_delta);
  scaled_change(local.phi_end, local.phi_start, scale, scratch.phi_delta);
  store.add_theta(scratch.theta_delta);
  store.add_phi(scratch.phi_delta);
  faults::crash_point(faults::CrashPoint::kParameterAdd);
  if (local.batch_moments) merge_statistics(store, *local.batch_moments);
  store.version().fetch_add(1);
  return true;
}

}  // namespace quadcrl::workers
