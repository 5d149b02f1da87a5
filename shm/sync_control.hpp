// The words of the parameter store's header that sync mode synchronises on (the protocol:
// shm/sync_group.hpp), and the seqlock that keeps a checkpoint from mixing two updates.
// Every field is a lock-free atomic, so it works across the processes that map the segment.
#pragma once

#include <atomic>
#include <cstdint>

namespace quadcrl::shm {

// The synchronisation words of sync mode (see shm/sync_group.hpp for the protocol).
struct alignas(64) SyncControl {
  std::atomic<std::uint64_t> barrier{0};  // epoch (16 bits) | generation (32) | arrived (16)
  std::atomic<std::uint32_t> wake{0};     // futex word, bumped whenever waiters must look again
  std::atomic<std::int32_t> leader{0};    // the worker whose θ, φ and statistics every round starts from
  // Even while θ, φ and the statistics in the store are consistent, odd while the leader
  // writes them (a seqlock, so a checkpoint never mixes two updates); see begin_publish.
  std::atomic<std::uint64_t> publish_sequence{0};
  // A proxy (shm/sync_group.hpp): 1 if the group's last member is one, and the sum the
  // workers announce to it: the generation of the sum's first barrier (high 32 bits) and its size.
  std::atomic<std::int32_t> has_proxy{0};
  std::atomic<std::uint64_t> proxy_sum{0};
};

// The writer's side of SyncControl::publish_sequence. Each value is derived from the one the
// writer finds, not bumped blindly: begin_publish stores the next odd value above it and
// returns it, end_publish stores the even one after. A writer that died in between left an
// odd value; the next begin_publish moves past it and end_publish makes the sequence even
// again, so one crash costs one round's snapshot, not every later one. Values only grow, so
// a reader that sees the same even value before and after its copy read one publish whole
// (a round republished after an abort gets new values). One writer at a time (the leader).
std::uint64_t begin_publish(SyncControl& sync);
void end_publish(SyncControl& sync, std::uint64_t begun);

}  // namespace quadcrl::shm
