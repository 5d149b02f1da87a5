#include "workers/mpi/mpi_proxy.hpp"

#include <algorithm>
#include <cstdio>
#include <memory>

#include "workers/mpi/async_exchange.hpp"
#include "workers/mpi/host_state.hpp"
#include "workers/mpi/proxy_context.hpp"
#include "workers/mpi/sync_bridge.hpp"

namespace quadcrl::workers {

std::string ProxyTraffic::summary() const {
  char text[256];
  if (updates > 0) {
    const double n = static_cast<double>(updates);
    std::snprintf(text, sizeof text,
                  "%lld updates; per update: %.1f sums, %.0f bytes, rollout %.4f s, compute %.4f s, reduce %.4f s",
                  static_cast<long long>(updates), exchanges / n, bytes / n, rollout_s / n, compute_s / n, seconds / n);
  } else {
    const double n = std::max<double>(exchanges, 1);
    std::snprintf(text, sizeof text, "%lld exchanges; per exchange: %.0f bytes, %.4f s", static_cast<long long>(exchanges),
                  bytes / n, seconds / n);
  }
  return text;
}

namespace {

// What an async client's first exchange counts from, read in the runner's thread before the
// proxy's starts: read there, a change a worker made first would never reach rank 0.
std::unique_ptr<HostState> starting_state(const std::string& job_id, const shm::StoreLayout& layout, const MpiWorld& world,
                                          const MpiProxyConfig& config) {
  if (config.sync || world.rank == 0) return nullptr;
  shm::ParameterStore store = shm::ParameterStore::attach(job_id, layout);
  auto state = std::make_unique<HostState>(empty_state(layout));
  read_host_state(store, *state);
  return state;
}

}  // namespace

MpiProxy::MpiProxy(const std::string& job_id, const shm::StoreLayout& layout, const MpiWorld& world, const MpiProxyConfig& config)
    : world_(world),
      config_(config),
      start_(starting_state(job_id, layout, world, config)),
      thread_([this, job_id, layout] { run(job_id, layout); }) {}

MpiProxy::~MpiProxy() {
  abandoned_.store(true);
  finish();
}

void MpiProxy::finish() {
  cancelled_.store(true);
  if (thread_.joinable()) thread_.join();
}

std::string MpiProxy::error() const {
  const std::lock_guard lock(error_mutex_);
  return error_;
}

ProxyTraffic MpiProxy::traffic() const { return traffic_; }

void MpiProxy::fail(const std::string& why) {
  const std::lock_guard lock(error_mutex_);
  error_ = "rank " + std::to_string(world_.rank) + "'s MPI proxy: " + why;
}

void MpiProxy::run(const std::string& job_id, const shm::StoreLayout& layout) {
  try {
    shm::ParameterStore store = shm::ParameterStore::attach(job_id, layout);
    const ProxyContext context{world_, config_, traffic_, abandoned_};
    if (config_.sync)
      serve_sync_group(store, context, cancelled_);
    else if (world_.rank == 0)
      serve_async_ranks(store, context);
    else
      exchange_with_rank_0(store, context, std::move(*start_));
  } catch (const std::exception& e) {
    fail(e.what());
  }
}

}  // namespace quadcrl::workers
