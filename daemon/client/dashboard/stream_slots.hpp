// A bound on the event streams the dashboard holds open at once: each holds one of the HTTP
// server's threads and one connection to quadcrld, so more than a few would starve the rest.
// Thread-safe (one atomic counter).
#pragma once

#include <atomic>
#include <memory>

namespace quadcrl::daemon {

class StreamSlots {
 public:
  explicit StreamSlots(int capacity) : capacity_(capacity) {}

  // A slot, given back when the last copy of the returned pointer goes; null when all are taken.
  std::shared_ptr<void> try_take() {
    for (int used = used_.load(); used < capacity_;)
      if (used_.compare_exchange_weak(used, used + 1)) return {static_cast<void*>(this), [this](void*) { used_.fetch_sub(1); }};
    return nullptr;
  }
  int used() const { return used_.load(); }

 private:
  const int capacity_;
  std::atomic<int> used_{0};
};

}  // namespace quadcrl::daemon
