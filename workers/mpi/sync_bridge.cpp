#include "workers/mpi/sync_bridge.hpp"

#include <mpi.h>

#include <algorithm>
#include <span>
#include <stdexcept>
#include <vector>

#include "core/clock.hpp"
#include "faults/crash_point.hpp"
#include "shm/sync_group.hpp"
#include "workers/mpi/proxy_context.hpp"

namespace quadcrl::workers {

namespace {

// Sync's split of each update's time between the proxy's exchanges (ProxyTraffic).
class UpdateClock {
 public:
  UpdateClock(shm::ParameterStore& store, ProxyTraffic& traffic)
      : store_(store), traffic_(traffic), updates_(store.updates().load()), last_(SteadyClock::now()) {}

  void exchange_starts() {
    const double gap = seconds_since(last_);
    if (const std::int64_t updates = store_.updates().load(); updates != updates_) {  // the leader counted one
      updates_ = updates;
      traffic_.updates += 1;
      traffic_.rollout_s += longest_gap_;
      traffic_.compute_s += gaps_ - longest_gap_;
      gaps_ = longest_gap_ = 0.0;
    }
    gaps_ += gap;
    longest_gap_ = std::max(longest_gap_, gap);
  }
  void exchange_ends() { last_ = SteadyClock::now(); }

 private:
  shm::ParameterStore& store_;
  ProxyTraffic& traffic_;
  std::int64_t updates_;
  SteadyClock::time_point last_;
  double gaps_ = 0.0, longest_gap_ = 0.0;
};

}  // namespace

void serve_sync_group(shm::ParameterStore& store, const ProxyContext& context, const std::atomic<bool>& cancelled) {
  shm::SyncGroup group(store, store.layout().worker_count - 1, &cancelled);
  std::vector<double> gathered;
  UpdateClock clock(store, context.traffic);
  const auto across_ranks = [&](std::span<double> host_sum) {
    const std::size_t n = host_sum.size();
    gathered.resize(n * context.world.size);
    faults::crash_point(faults::CrashPoint::kMpiExchange);
    clock.exchange_starts();
    const SteadyClock::time_point start = SteadyClock::now();
    MPI_Request request;
    MPI_Iallgather(host_sum.data(), static_cast<int>(n), MPI_DOUBLE, gathered.data(), static_cast<int>(n), MPI_DOUBLE,
                   MPI_COMM_WORLD, &request);
    context.wait("the other ranks' sums", request);
    for (std::size_t k = 0; k < n; ++k) {
      double sum = 0.0;
      for (int r = 0; r < context.world.size; ++r) sum += gathered[r * n + k];  // rank order: the same bits everywhere
      host_sum[k] = sum;
    }
    context.traffic.seconds += seconds_since(start);
    context.traffic.bytes += static_cast<std::int64_t>(n * sizeof(double) * context.world.size);
    context.traffic.exchanges += 1;
    clock.exchange_ends();
  };
  try {
    group.rejoin();
    for (;;) group.serve_as_proxy(across_ranks);
  } catch (const shm::SyncCancelled&) {
    // The host's workers have exited.
  } catch (const shm::SyncAborted&) {
    throw std::runtime_error(
        "a worker of this host died, and a sync round cannot restart on one host alone; "
        "resume the job from its checkpoint");
  }
}

}  // namespace quadcrl::workers
