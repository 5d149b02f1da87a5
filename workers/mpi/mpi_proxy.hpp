// A rank's proxy: the thread of its job runner that is the host's only MPI caller (the shape
// and why: workers/mpi/mpi_world.hpp). It works on its own mapping of the job's segment.
//   sync   the last member of the host's sync group: every sum of the workers is summed over
//          the ranks (MPI_Iallgather of the hosts' sums, added in rank order) before they go on;
//   async  rank 0 serves the others; every other rank, every ~20 ms, sends rank 0 what its
//          host's store gained since the last exchange (θ, φ, the normaliser's sums, env
//          steps, updates, version) and its workers' metrics records, and adds what rank 0's
//          store holds beyond its own back into its store (adds, not overwrites: HOGWILD
//          changes made meanwhile stay). The version therefore counts every host's updates,
//          and the staleness rule (workers/concurrent/async_update.hpp) counts them across hosts (late
//          by up to one exchange). Rank 0's answer carries the stop: a rank stops once rank 0
//          or the rank itself asks to, and rank 0's proxy ends when every rank was told.
// Waits poll MPI (MPI_Test) with short sleeps: a blocking MPI wait spins a core the workers need.
// Waiting longer than `peer_timeout_s` for the other ranks is an error of the job.
#pragma once

#include <atomic>
#include <cstdint>
#include <memory>
#include <mutex>
#include <string>
#include <thread>

#include "shm/parameter_store.hpp"
#include "workers/mpi/mpi_world.hpp"

namespace quadcrl::workers {

// What the proxy moved: exchanges (sync: sums; async: messages), payload bytes it sent and
// received, and seconds spent in them (waiting for the other ranks included). Sync also
// splits the time of the `updates` it saw between its exchanges: the longest gap of an
// update is its rollout (and GAE; the host's slowest worker), the other gaps its compute.
struct ProxyTraffic {
  std::int64_t exchanges = 0;
  std::int64_t bytes = 0;
  double seconds = 0.0;
  std::int64_t updates = 0;
  double rollout_s = 0.0, compute_s = 0.0;

  std::string summary() const;  // per update (sync) or per exchange (async)
};

struct ProxyContext;
struct HostState;

struct MpiProxyConfig {
  bool sync = true;
  int workers = 1;  // per rank
  std::int64_t max_steps = 0;
  double peer_timeout_s = 600.0;
};

class MpiProxy {
 public:
  // Starts the thread on the segment of `job_id` (which must exist; in sync mode with the
  // group's proxy added, shm::add_sync_proxy).
  MpiProxy(const std::string& job_id, const shm::StoreLayout& layout, const MpiWorld& world, const MpiProxyConfig& config);
  ~MpiProxy();
  MpiProxy(const MpiProxy&) = delete;
  MpiProxy& operator=(const MpiProxy&) = delete;

  // Waits for the thread to end. Sync: call once the host's workers have exited (it stops
  // the proxy's wait for them). Async: the thread ends once every rank was told to stop.
  void finish();
  // The thread's failure, naming the rank; empty while it works.
  std::string error() const;
  ProxyTraffic traffic() const;  // after finish()

 private:
  void run(const std::string& job_id, const shm::StoreLayout& layout);
  void fail(const std::string& why);

  const MpiWorld world_;
  const MpiProxyConfig config_;
  std::atomic<bool> cancelled_{false};  // sync: the workers are gone, the group's wait ends
  std::atomic<bool> abandoned_{false};  // every wait ends: the runner is failing
  mutable std::mutex error_mutex_;
  std::string error_;
  ProxyTraffic traffic_;
  std::unique_ptr<HostState> start_;  // async, ranks other than 0: the state the job started from
  std::thread thread_;
};

}  // namespace quadcrl::workers
