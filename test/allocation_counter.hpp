// Counts C++ heap allocations of the whole test program (operator new is replaced in
// allocation_counter.cpp), for tests that a hot loop allocates nothing.
#pragma once

namespace quadcrl::testing {

long allocation_count();

}  // namespace quadcrl::testing
