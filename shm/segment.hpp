// Inside the parameter store's segment (shm/parameter_store.hpp): the structures laid out in
// it and where each one starts. Private to shm/: the store's translation units — the
// segment and its parameters (parameter_store.cpp), the metrics ring (metrics_ring.cpp) and
// the shared statistics (shared_statistics.cpp) — share it, nothing else includes it.
#pragma once

#include <pthread.h>

#include <array>
#include <atomic>
#include <cstddef>
#include <cstdint>
#include <type_traits>

#include <boost/interprocess/mapped_region.hpp>
#include <boost/interprocess/shared_memory_object.hpp>

#include "shm/parameter_store.hpp"

namespace quadcrl::shm::segment {

inline constexpr char kMagic[8] = {'Q', 'C', 'R', 'L', 'S', 'H', 'M', '1'};
inline constexpr std::size_t kAlign = 64;

struct alignas(64) SegmentHeader {
  char magic[8];
  std::uint32_t layout_version;
  std::uint64_t total_bytes;
  StoreLayout layout;
  std::int32_t creator_pid;
  std::uint64_t creator_start_ticks;
  std::atomic<std::int64_t> env_steps{0}, updates{0}, version{0};
  std::atomic<std::int64_t> ring_head{0};
  std::atomic<std::int32_t> stop{0};
  SyncControl sync;
};

// A record travels through the ring as atomic words, so that a reader copying it while a
// later lap overwrites it reads stale or new words, never a torn one (the sequence check then
// discards the copy) — and no plain access races with another.
static_assert(std::is_trivially_copyable_v<MetricsRecord>);
inline constexpr std::size_t kRecordWords = (sizeof(MetricsRecord) + 7) / 8;
using RecordWords = std::array<std::uint64_t, kRecordWords>;

struct RingEntry {
  // 2t+1 while ticket t is being written, 2t+2 once it is complete (a seqlock).
  std::atomic<std::int64_t> sequence{0};
  // Who writes ticket t, set before the sequence turns odd: a reader that finds the entry
  // odd and this process gone knows the record is torn for good.
  std::atomic<std::int32_t> writer_pid{0};
  std::atomic<std::uint64_t> writer_start_ticks{0};
  std::array<std::atomic<std::uint64_t>, kRecordWords> words{};
};

static_assert(std::atomic<std::int64_t>::is_always_lock_free && std::atomic<double>::is_always_lock_free &&
                  std::atomic_ref<float>::is_always_lock_free,
              "cross-process atomics must be lock-free");

inline std::size_t align_up(std::size_t n) { return (n + kAlign - 1) / kAlign * kAlign; }

// Two copies of {count, mean[statistics_size], m2[statistics_size]} follow (64-byte aligned):
// the committed one and the scratch one a holder of the mutex works on (with_statistics).
struct Statistics {
  pthread_mutex_t mutex;  // PTHREAD_PROCESS_SHARED and PTHREAD_MUTEX_ROBUST
  int committed = 0;      // which copy; read and written only under the mutex
};

inline std::size_t statistics_copy_doubles(const StoreLayout& l) { return 1 + 2 * static_cast<std::size_t>(l.statistics_size); }

struct Offsets {
  std::size_t slots, ring, statistics, theta, phi, sync, total;
};

inline Offsets offsets_of(const StoreLayout& l) {
  Offsets o;
  o.slots = align_up(sizeof(SegmentHeader));
  o.ring = align_up(o.slots + sizeof(WorkerSlot) * static_cast<std::size_t>(l.worker_count));
  o.statistics = align_up(o.ring + sizeof(RingEntry) * static_cast<std::size_t>(l.metrics_capacity));
  o.theta = align_up(o.statistics + align_up(sizeof(Statistics)) + 2 * sizeof(double) * statistics_copy_doubles(l));
  o.phi = align_up(o.theta + sizeof(float) * static_cast<std::size_t>(l.theta_count));
  o.sync = align_up(o.phi + sizeof(float) * static_cast<std::size_t>(l.phi_count));
  o.total = align_up(o.sync + sizeof(double) * static_cast<std::size_t>(l.sync_buffer_size) * l.worker_count);
  return o;
}

// Initialises the statistics' mutex in a new segment (shared_statistics.cpp); throws
// std::system_error naming the segment.
void init_statistics(Statistics& statistics, const std::string& segment_name);

}  // namespace quadcrl::shm::segment

namespace quadcrl::shm {

struct ParameterStore::Mapping {
  boost::interprocess::shared_memory_object object;
  boost::interprocess::mapped_region region;
  segment::SegmentHeader& header() { return *static_cast<segment::SegmentHeader*>(region.get_address()); }
  char* base() { return static_cast<char*>(region.get_address()); }
};

}  // namespace quadcrl::shm
