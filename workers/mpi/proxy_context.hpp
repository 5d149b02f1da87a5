// What a rank's proxy loops share (workers/mpi/mpi_proxy.hpp): the rank, the job, the
// counts, and the flag that abandons every wait. Used on the proxy's thread only, except
// `abandoned`, which the runner's thread raises.
#pragma once

#include <mpi.h>

#include <atomic>
#include <chrono>
#include <stdexcept>
#include <string>
#include <thread>

#include "core/clock.hpp"
#include "workers/mpi/mpi_proxy.hpp"
#include "workers/mpi/mpi_world.hpp"

namespace quadcrl::workers {

// What a proxy's loops share: the rank, the job, the counts, and the flag that abandons
// every wait (the runner failed; MPI_Abort follows). A wait longer than the peer timeout
// throws std::runtime_error naming what it waited for.
struct ProxyContext {
  const MpiWorld world;
  const MpiProxyConfig config;
  ProxyTraffic& traffic;
  const std::atomic<bool>& abandoned;

  // Waits until `ready()` (an MPI_Test) without spinning a core the workers need.
  template <class Ready>
  void wait(const char* what, Ready ready) const {
    const SteadyClock::time_point start = SteadyClock::now();
    while (!ready()) {
      if (abandoned.load()) throw std::runtime_error("abandoned while waiting for " + std::string(what));
      if (seconds_since(start) > config.peer_timeout_s)
        throw std::runtime_error("waited " + std::to_string(static_cast<int>(config.peer_timeout_s)) + " s for " + what);
      std::this_thread::sleep_for(std::chrono::microseconds(50));
    }
  }
  void wait(const char* what, MPI_Request& request, MPI_Status* status = MPI_STATUS_IGNORE) const {
    wait(what, [&] {
      int done = 0;
      MPI_Test(&request, &done, status);
      return done != 0;
    });
  }
};

}  // namespace quadcrl::workers
