// A host's learning state as the async exchange between ranks sees it (workers/mpi/mpi_proxy.hpp):
// θ, φ, the normaliser as sums (count, Σx, Σx² — additive, unlike mean and m2) and the
// counters, read from and added into a host's parameter store. Not thread-safe: one proxy
// thread owns each HostState.
#pragma once

#include <cstdint>
#include <vector>

#include "shm/parameter_store.hpp"

namespace quadcrl::workers {

struct HostState {
  std::vector<float> theta, phi;
  std::vector<double> sums;
  std::int64_t steps = 0, updates = 0, version = 0;
};

// A state of the layout's sizes, all zero.
HostState empty_state(const shm::StoreLayout& layout);
// Reads the store's state into `s` (sized by empty_state).
void read_host_state(shm::ParameterStore& store, HostState& s);
// out = a − b, field by field (all three of one layout).
void difference(const HostState& a, const HostState& b, HostState& out);
// Adds `delta` into the store, the statistics under their lock so that no merge is lost.
// `scratch` holds delta.sums.size() doubles: nothing allocates while the lock is held.
void add_to_store(shm::ParameterStore& store, const HostState& delta, std::vector<double>& scratch);

}  // namespace quadcrl::workers
