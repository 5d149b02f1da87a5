// Sync mode across hosts (how it works: workers/mpi/mpi_proxy.hpp): the proxy is the last
// member of its host's sync group, and every sum the host's workers make is summed over the
// ranks before they go on. Runs on the proxy's thread.
#pragma once

#include <atomic>

#include "shm/parameter_store.hpp"

namespace quadcrl::workers {

struct ProxyContext;

// Serves the host's sync group until `cancelled` (the host's workers have exited). Throws
// std::runtime_error when a worker of this host died (a sync round cannot restart on one
// host alone) or a peer rank is past its timeout.
void serve_sync_group(shm::ParameterStore& store, const ProxyContext& context, const std::atomic<bool>& cancelled);

}  // namespace quadcrl::workers
