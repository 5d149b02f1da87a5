#include "shm/sync_control.hpp"

namespace quadcrl::shm {

std::uint64_t begin_publish(SyncControl& sync) {
  const std::uint64_t found = sync.publish_sequence.load(std::memory_order_relaxed);
  const std::uint64_t begun = found % 2 == 0 ? found + 1 : found + 2;  // past a dead writer's odd value
  // Relaxed: write_theta and write_phi store with release, which keeps this value before
  // theirs; the statistics are written under their mutex.
  sync.publish_sequence.store(begun, std::memory_order_relaxed);
  return begun;
}

void end_publish(SyncControl& sync, std::uint64_t begun) { sync.publish_sequence.store(begun + 1, std::memory_order_release); }

}  // namespace quadcrl::shm
