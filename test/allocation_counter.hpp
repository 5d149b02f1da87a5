// Counts the heap allocations of the whole test program — malloc, calloc, realloc and the
// aligned allocators, so also operator new (which calls malloc) and the allocations made
// inside shared libraries such as libode and libmujoco — for tests that a hot loop
// allocates nothing. See allocation_counter.cpp for how.
#pragma once

namespace quadcrl::testing {

long allocation_count();

// The allocations (of every thread) made while `f()` runs.
template <class F>
long allocations_during(F&& f) {
  const long before = allocation_count();
  f();
  return allocation_count() - before;
}

}  // namespace quadcrl::testing
