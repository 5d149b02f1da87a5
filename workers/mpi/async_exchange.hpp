// The async exchange between ranks (how it works: workers/mpi/mpi_proxy.hpp). Each side runs
// on its rank's proxy thread until every rank was told to stop; errors (a truncated
// message, a peer past its timeout) are thrown as std::runtime_error.
#pragma once

#include "shm/parameter_store.hpp"
#include "workers/mpi/host_state.hpp"

namespace quadcrl::workers {

struct ProxyContext;

// Rank 0: applies each rank's change to its store (the job's) and answers with the store's
// state, until every other rank was told to stop.
void serve_async_ranks(shm::ParameterStore& store, const ProxyContext& context);
// Any other rank: every ~20 ms sends rank 0 what its host's store gained since `start` (the
// state rank 0 started from too), and adds back what rank 0 holds beyond it, until rank 0
// answers with the stop.
void exchange_with_rank_0(shm::ParameterStore& store, const ProxyContext& context, HostState start);

}  // namespace quadcrl::workers
