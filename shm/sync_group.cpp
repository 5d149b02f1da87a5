#include "shm/sync_group.hpp"

#include <linux/futex.h>
#include <sys/syscall.h>
#include <time.h>
#include <unistd.h>

#include <cstring>

#include "core/clock.hpp"

namespace quadcrl::shm {

namespace {

// The barrier word's fields.
std::uint32_t epoch_of(std::uint64_t w) { return static_cast<std::uint32_t>(w >> 48); }
std::uint32_t generation_of(std::uint64_t w) { return static_cast<std::uint32_t>(w >> 16); }
std::uint32_t arrived_of(std::uint64_t w) { return static_cast<std::uint32_t>(w & 0xffff); }
std::uint64_t pack(std::uint32_t epoch, std::uint32_t generation, std::uint32_t arrived) {
  return (std::uint64_t{epoch & 0xffff} << 48) | (std::uint64_t{generation} << 16) | arrived;
}

static_assert(sizeof(std::atomic<std::uint32_t>) == sizeof(std::uint32_t), "the futex word must be a plain 32-bit int");

// Process-shared futex (no FUTEX_PRIVATE_FLAG: the word lives in shared memory).
void futex_wait(std::atomic<std::uint32_t>& word, std::uint32_t seen, long timeout_ns) {
  const timespec timeout{0, timeout_ns};
  ::syscall(SYS_futex, reinterpret_cast<std::uint32_t*>(&word), FUTEX_WAIT, seen, &timeout, nullptr, 0);
}

void wake_all(std::atomic<std::uint32_t>& word) {
  word.fetch_add(1, std::memory_order_acq_rel);
  ::syscall(SYS_futex, reinterpret_cast<std::uint32_t*>(&word), FUTEX_WAKE, INT32_MAX, nullptr, nullptr, 0);
}

// values = Σ of the first `workers` members' buffers, in member order.
void add_parts(ParameterStore& store, int workers, std::span<double> values) {
  for (std::size_t k = 0; k < values.size(); ++k) values[k] = 0.0;
  for (int w = 0; w < workers; ++w) {
    const double* part = store.sync_buffer(w).data();
    for (std::size_t k = 0; k < values.size(); ++k) values[k] += part[k];
  }
}

}  // namespace

SyncGroup::SyncGroup(ParameterStore& store, int worker, const std::atomic<bool>* cancelled)
    : store_(store),
      control_(store.sync_control()),
      slot_(store.slot(worker)),
      worker_(worker),
      size_(store.layout().worker_count),
      cancelled_(cancelled) {
  if (store.layout().sync_buffer_size < 1) throw std::invalid_argument("sync group: the store has no sync buffers");
}

bool SyncGroup::leader() const { return control_.leader.load(std::memory_order_acquire) == worker_; }

void SyncGroup::rejoin() {
  epoch_ = epoch_of(control_.barrier.load(std::memory_order_acquire));
  barrier();
}

void SyncGroup::barrier() { pass_barrier(); }

std::uint32_t SyncGroup::pass_barrier() {
  std::uint64_t w = control_.barrier.load(std::memory_order_acquire), next = 0;
  do {
    if (epoch_of(w) != epoch_) throw SyncAborted();
    const std::uint32_t arrived = arrived_of(w) + 1;
    next = arrived == static_cast<std::uint32_t>(size_) ? pack(epoch_, generation_of(w) + 1, 0)
                                                        : pack(epoch_, generation_of(w), arrived);
  } while (!control_.barrier.compare_exchange_weak(w, next, std::memory_order_acq_rel, std::memory_order_acquire));
  const std::uint32_t generation = generation_of(w);
  if (generation_of(next) != generation) {
    wake_all(control_.wake);
    return generation;
  }
  for (;;) {
    const std::uint32_t seen = control_.wake.load(std::memory_order_acquire);
    const std::uint64_t now = control_.barrier.load(std::memory_order_acquire);
    // Completion first: abort_sync_round keeps the generation, so a barrier that completed
    // just before the epoch changed still counts as passed.
    if (generation_of(now) != generation) return generation;
    if (epoch_of(now) != epoch_) throw SyncAborted();
    if (cancelled_ && cancelled_->load(std::memory_order_acquire)) throw SyncCancelled();
    futex_wait(control_.wake, seen, 50'000'000);
    slot_.heartbeat_ns.store(monotonic_ns(), std::memory_order_relaxed);
  }
}

bool SyncGroup::proxied() const { return control_.has_proxy.load(std::memory_order_acquire) != 0; }

void SyncGroup::sum(std::span<double> values) {
  if (values.size() > static_cast<std::size_t>(store_.layout().sync_buffer_size))
    throw std::invalid_argument("sync group: " + std::to_string(values.size()) + " values exceed the sync buffer");
  std::memcpy(store_.sync_buffer(worker_).data(), values.data(), values.size_bytes());
  if (proxied()) {
    // The barrier about to be entered cannot pass without this worker: its generation is current.
    const std::uint64_t generation = generation_of(control_.barrier.load(std::memory_order_acquire));
    control_.proxy_sum.store(generation << 32 | values.size(), std::memory_order_relaxed);
    barrier();
    barrier();  // the proxy has written the sum over every host
    std::memcpy(values.data(), store_.sync_buffer(size_ - 1).data(), values.size_bytes());
    return;
  }
  barrier();
  add_parts(store_, size_, values);
  barrier();  // nobody overwrites a buffer before every worker has read it
}

void SyncGroup::serve_as_proxy(const std::function<void(std::span<double>)>& across) {
  const std::uint32_t generation = pass_barrier();
  // Announced before the workers arrived. Tagged with the barrier's generation: after a
  // plain barrier a fast worker may already announce the next one's sum.
  const std::uint64_t announced = control_.proxy_sum.load(std::memory_order_relaxed);
  if (announced >> 32 != generation) return;  // a plain barrier
  const auto size = static_cast<std::size_t>(announced & 0xffffffffu);
  const std::span<double> host_sum = store_.sync_buffer(worker_).first(size);
  add_parts(store_, size_ - 1, host_sum);
  across(host_sum);
  barrier();
}

void abort_sync_round(ParameterStore& store, int new_leader) {
  SyncControl& c = store.sync_control();
  c.leader.store(new_leader, std::memory_order_release);
  std::uint64_t w = c.barrier.load(std::memory_order_acquire);
  while (!c.barrier.compare_exchange_weak(w, pack(epoch_of(w) + 1, generation_of(w), 0), std::memory_order_acq_rel)) {
  }
  wake_all(c.wake);
}

void add_sync_proxy(ParameterStore& store) { store.sync_control().has_proxy.store(1, std::memory_order_release); }

}  // namespace quadcrl::shm
