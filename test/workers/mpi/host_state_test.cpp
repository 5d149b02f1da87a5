#include "workers/mpi/host_state.hpp"

#include <unistd.h>

#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "test/allocation_counter.hpp"

namespace quadcrl::workers {
namespace {

shm::ParameterStore store_for(const std::string& name, const shm::StoreLayout& layout) {
  return shm::ParameterStore::create(name + "-" + std::to_string(::getpid()), layout);
}

// A rank's proxy holds the statistics' cross-process lock while it adds another host's
// change: nothing may allocate in there, nor anywhere in the add.
TEST(HostState, AddingAChangeAllocatesNothing) {
  const shm::StoreLayout layout{8, 4, 1, 16, 3};
  shm::ParameterStore store = store_for("test-host-state", layout);
  HostState delta = empty_state(layout);
  delta.theta.assign(8, 0.5f);
  delta.sums = {2.0, 1.0, 2.0, 3.0, 1.0, 4.0, 9.0};
  std::vector<double> scratch(delta.sums.size());
  EXPECT_EQ(quadcrl::testing::allocations_during([&] { add_to_store(store, delta, scratch); }), 0);
  EXPECT_EQ(store.env_steps().load(), 0);
  HostState now = empty_state(layout);
  read_host_state(store, now);
  EXPECT_EQ(now.theta, delta.theta);
  EXPECT_EQ(now.sums, delta.sums);  // two samples, means (0.5, 1, 1.5): the sums come back exactly
}

// What one rank adds is the difference of two of its states: a round trip through the
// store adds exactly that (θ, φ, the normaliser's sums and the counters).
TEST(HostState, TheDifferenceOfTwoStatesAddsBackToTheLaterOne) {
  const shm::StoreLayout layout{4, 2, 1, 16, 1};
  shm::ParameterStore store = store_for("test-host-diff", layout);
  HostState before = empty_state(layout), after = empty_state(layout), delta = empty_state(layout);
  store.add_theta(std::vector<float>{10, 10, 10, 10});  // where the later state is counted from
  store.env_steps().fetch_add(50);
  store.updates().fetch_add(1);
  store.version().fetch_add(1);
  read_host_state(store, before);
  store.add_theta(std::vector<float>{1, 2, 3, 4});
  store.add_phi(std::vector<float>{5, 6});
  store.env_steps().fetch_add(100);
  store.updates().fetch_add(2);
  store.version().fetch_add(2);
  read_host_state(store, after);
  difference(after, before, delta);
  EXPECT_EQ(delta.theta, (std::vector<float>{1, 2, 3, 4}));
  EXPECT_EQ(delta.steps, 100);
  EXPECT_EQ(delta.updates, 2);
  EXPECT_EQ(delta.version, 2);
  std::vector<double> scratch(delta.sums.size());
  add_to_store(store, delta, scratch);
  EXPECT_EQ(store.env_steps().load(), 250);
  EXPECT_EQ(store.version().load(), 5);
  std::vector<float> phi(2);
  store.read_phi(phi);
  EXPECT_EQ(phi, (std::vector<float>{10, 12}));
}

TEST(HostState, AScratchOfTheWrongSizeIsRefused) {
  const shm::StoreLayout layout{4, 2, 1, 16, 2};
  shm::ParameterStore store = store_for("test-host-scratch", layout);
  std::vector<double> scratch(1);
  EXPECT_THROW(add_to_store(store, empty_state(layout), scratch), std::invalid_argument);
}

}  // namespace
}  // namespace quadcrl::workers
