#include "test/allocation_counter.hpp"

#include <cstdlib>
#include <memory>

#include <gtest/gtest.h>
#include <ode/ode.h>

namespace quadcrl::testing {
namespace {

TEST(AllocationCounter, CountsNothingWhenNothingIsAllocated) {
  volatile int x = 0;
  EXPECT_EQ(allocations_during([&] { x = x + 1; }), 0);
}

TEST(AllocationCounter, CountsMallocCallocReallocAndNew) {
  void* volatile p = nullptr;  // volatile: the compiler may not elide a malloc/free pair
  EXPECT_EQ(allocations_during([&] { p = std::malloc(24); }), 1);
  EXPECT_EQ(allocations_during([&] { p = std::realloc(p, 1 << 20); }), 1);
  std::free(p);
  EXPECT_EQ(allocations_during([&] { p = std::calloc(3, 8); }), 1);
  std::free(p);
  EXPECT_EQ(allocations_during([&] { p = std::aligned_alloc(64, 256); }), 1);
  std::free(p);
  std::unique_ptr<double[]> q;
  EXPECT_EQ(allocations_during([&] { q = std::make_unique<double[]>(7); }), 1);
}

// The point of counting malloc: the simulators' own allocations, inside their shared libraries.
TEST(AllocationCounter, CountsAllocationsInsideLibode) {
  dInitODE2(0);
  dWorldID world = nullptr;
  EXPECT_GT(allocations_during([&] { world = dWorldCreate(); }), 0);
  dWorldDestroy(world);
  dCloseODE();
}

}  // namespace
}  // namespace quadcrl::testing
