#include "shm/parameter_store.hpp"

#include "faults/crash_point.hpp"
#include "shm/process_identity.hpp"

#include <pthread.h>
#include <signal.h>
#include <time.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <cerrno>
#include <cstring>
#include <new>
#include <optional>
#include <type_traits>
#include <stdexcept>
#include <system_error>

#include <boost/interprocess/mapped_region.hpp>
#include <boost/interprocess/shared_memory_object.hpp>

namespace quadcrl::shm {

std::int64_t monotonic_ns() {
  timespec t{};
  ::clock_gettime(CLOCK_MONOTONIC, &t);
  return static_cast<std::int64_t>(t.tv_sec) * 1'000'000'000 + t.tv_nsec;
}

namespace bip = boost::interprocess;

namespace {

constexpr char kMagic[8] = {'Q', 'C', 'R', 'L', 'S', 'H', 'M', '1'};
constexpr std::size_t kAlign = 64;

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
constexpr std::size_t kRecordWords = (sizeof(MetricsRecord) + 7) / 8;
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

std::size_t align_up(std::size_t n) { return (n + kAlign - 1) / kAlign * kAlign; }

// Two copies of {count, mean[statistics_size], m2[statistics_size]} follow (64-byte aligned):
// the committed one and the scratch one a holder of the mutex works on (with_statistics).
struct Statistics {
  pthread_mutex_t mutex;  // PTHREAD_PROCESS_SHARED and PTHREAD_MUTEX_ROBUST
  int committed = 0;      // which copy; read and written only under the mutex
};

std::size_t statistics_copy_doubles(const StoreLayout& l) { return 1 + 2 * static_cast<std::size_t>(l.statistics_size); }

void init_robust_mutex(pthread_mutex_t& mutex, const std::string& name) {
  pthread_mutexattr_t attributes;
  int rc = ::pthread_mutexattr_init(&attributes);
  if (rc == 0) rc = ::pthread_mutexattr_setpshared(&attributes, PTHREAD_PROCESS_SHARED);
  if (rc == 0) rc = ::pthread_mutexattr_setrobust(&attributes, PTHREAD_MUTEX_ROBUST);
  if (rc == 0) rc = ::pthread_mutex_init(&mutex, &attributes);
  ::pthread_mutexattr_destroy(&attributes);
  if (rc != 0) throw std::system_error(rc, std::generic_category(), "statistics mutex of " + name);
}

struct Offsets {
  std::size_t slots, ring, statistics, theta, phi, sync, total;
};

Offsets offsets_of(const StoreLayout& l) {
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

[[noreturn]] void rethrow_as_system_error(const bip::interprocess_exception& e, const std::string& what) {
  const int native = e.get_native_error();
  throw std::system_error(native != 0 ? native : EIO, std::generic_category(), what + ": " + e.what());
}

void validate_job_id(const std::string& id) {
  if (id.empty() || id.size() > 64 ||
      id.find_first_not_of("ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789_-") != std::string::npos)
    throw std::invalid_argument("job id '" + id + "' must be 1-64 characters of [A-Za-z0-9_-]");
}

std::span<float> floats(void* base, std::size_t offset, std::int64_t count) {
  return {reinterpret_cast<float*>(static_cast<char*>(base) + offset), static_cast<std::size_t>(count)};
}

// Whole copies load with acquire and store with release (plain moves on x86, as relaxed
// ones): that orders a publish's values after its odd sequence value and a snapshot's
// second look at the sequence after its values (begin_publish) without fences, which
// ThreadSanitizer does not model.
void copy_out(std::span<float> from, std::span<float> out) {
  if (out.size() != from.size()) throw std::invalid_argument("parameter store: buffer size does not match the segment");
  for (std::size_t i = 0; i < from.size(); ++i) out[i] = std::atomic_ref<float>(from[i]).load(std::memory_order_acquire);
}

void copy_in(std::span<float> to, std::span<const float> values) {
  if (values.size() != to.size()) throw std::invalid_argument("parameter store: buffer size does not match the segment");
  for (std::size_t i = 0; i < to.size(); ++i) std::atomic_ref<float>(to[i]).store(values[i], std::memory_order_release);
}

void accumulate(std::span<float> to, std::span<const float> delta, Accumulate mode) {
  if (delta.size() != to.size()) throw std::invalid_argument("parameter store: delta size does not match the segment");
  if (mode == Accumulate::kLossless) {
    for (std::size_t i = 0; i < to.size(); ++i) std::atomic_ref<float>(to[i]).fetch_add(delta[i], std::memory_order_relaxed);
    return;
  }
  // HOGWILD: a load and a store, no read-modify-write; a concurrent add may be lost.
  for (std::size_t i = 0; i < to.size(); ++i) {
    std::atomic_ref<float> x(to[i]);
    x.store(x.load(std::memory_order_relaxed) + delta[i], std::memory_order_relaxed);
  }
}

}  // namespace

void StoreLayout::validate() const {
  constexpr std::int64_t kMaxFloats = std::int64_t{1} << 30;
  if (theta_count < 1 || theta_count > kMaxFloats || phi_count < 0 || phi_count > kMaxFloats)
    throw std::invalid_argument("parameter store: θ must hold 1..2^30 floats and φ 0..2^30");
  if (worker_count < 1 || worker_count > kMaxWorkers)
    throw std::invalid_argument("parameter store: worker count must be in [1, " + std::to_string(kMaxWorkers) + "]");
  if (metrics_capacity < 1 || metrics_capacity > (1 << 20))
    throw std::invalid_argument("parameter store: metrics capacity must be in [1, 2^20]");
  if (statistics_size < 0 || statistics_size > 65536)
    throw std::invalid_argument("parameter store: statistics size must be in [0, 65536]");
  if (sync_buffer_size < 0 || sync_buffer_size > kMaxFloats)
    throw std::invalid_argument("parameter store: sync buffer size must be in [0, 2^30]");
}

struct ParameterStore::Mapping {
  bip::shared_memory_object object;
  bip::mapped_region region;
  SegmentHeader& header() { return *static_cast<SegmentHeader*>(region.get_address()); }
  char* base() { return static_cast<char*>(region.get_address()); }
};

std::string ParameterStore::segment_name(const std::string& job_id) {
  validate_job_id(job_id);
  return "quadcrl." + job_id;
}

bool ParameterStore::remove(const std::string& job_id) { return bip::shared_memory_object::remove(segment_name(job_id).c_str()); }

ParameterStore ParameterStore::create(const std::string& job_id, const StoreLayout& layout) {
  layout.validate();
  const std::string name = segment_name(job_id);
  const Offsets off = offsets_of(layout);
  auto mapping = std::make_unique<Mapping>();
  for (int attempt = 0;; ++attempt) {
    try {
      mapping->object = bip::shared_memory_object(bip::create_only, name.c_str(), bip::read_write, bip::permissions(0600));
      break;
    } catch (const bip::interprocess_exception& e) {
      if (e.get_error_code() != bip::already_exists_error || attempt > 0) rethrow_as_system_error(e, "create " + name);
    }
    // It exists: take it over only if whoever created it is gone.
    bip::shared_memory_object existing(bip::open_only, name.c_str(), bip::read_only);
    bip::offset_t size = 0;
    existing.get_size(size);
    if (static_cast<std::size_t>(size) < sizeof(SegmentHeader))
      throw std::runtime_error("shared memory " + name + " exists but is no quadcrl segment; remove /dev/shm/" + name);
    bip::mapped_region peek(existing, bip::read_only, 0, sizeof(SegmentHeader));
    const auto* h = static_cast<const SegmentHeader*>(peek.get_address());
    if (std::memcmp(h->magic, kMagic, sizeof kMagic) != 0)
      throw std::runtime_error("shared memory " + name + " exists but is no quadcrl segment; remove /dev/shm/" + name);
    if (process_alive(h->creator_pid, h->creator_start_ticks))
      throw std::runtime_error("shared memory " + name + " is in use by the job of pid " + std::to_string(h->creator_pid));
    bip::shared_memory_object::remove(name.c_str());  // stale: its creator died
  }
  try {
    mapping->object.truncate(static_cast<bip::offset_t>(off.total));
    mapping->region = bip::mapped_region(mapping->object, bip::read_write);
  } catch (const bip::interprocess_exception& e) {
    bip::shared_memory_object::remove(name.c_str());
    rethrow_as_system_error(e, "size " + name);
  }
  char* base = mapping->base();
  auto* header = new (base) SegmentHeader{};
  for (int w = 0; w < layout.worker_count; ++w) new (base + off.slots + w * sizeof(WorkerSlot)) WorkerSlot{};
  for (int r = 0; r < layout.metrics_capacity; ++r) new (base + off.ring + r * sizeof(RingEntry)) RingEntry{};
  init_robust_mutex((new (base + off.statistics) Statistics{})->mutex, name);
  header->layout_version = kLayoutVersion;
  header->total_bytes = off.total;
  header->layout = layout;
  header->creator_pid = ::getpid();
  header->creator_start_ticks = process_start_ticks(::getpid());
  // Last, each byte a release store (after everything above): attachers check it first.
  for (std::size_t i = 0; i < sizeof kMagic; ++i) std::atomic_ref<char>(header->magic[i]).store(kMagic[i], std::memory_order_release);
  return ParameterStore(std::move(mapping), layout, true, job_id);
}

ParameterStore ParameterStore::attach(const std::string& job_id, const StoreLayout& expected) {
  expected.validate();
  const std::string name = segment_name(job_id);
  auto mapping = std::make_unique<Mapping>();
  try {
    mapping->object = bip::shared_memory_object(bip::open_only, name.c_str(), bip::read_write);
    mapping->region = bip::mapped_region(mapping->object, bip::read_write);
  } catch (const bip::interprocess_exception& e) {
    rethrow_as_system_error(e, "attach " + name);
  }
  const std::size_t size = mapping->region.get_size();
  const SegmentHeader& h = mapping->header();
  auto refuse = [&](const std::string& why) { throw std::runtime_error("attach " + name + ": " + why); };
  if (size < sizeof(SegmentHeader) || std::memcmp(h.magic, kMagic, sizeof kMagic) != 0) refuse("not a quadcrl segment");
  if (h.layout_version != kLayoutVersion)
    refuse("layout version " + std::to_string(h.layout_version) + ", this build uses " + std::to_string(kLayoutVersion));
  if (!(h.layout == expected))
    refuse("sizes differ (segment: θ " + std::to_string(h.layout.theta_count) + ", φ " + std::to_string(h.layout.phi_count) +
           ", " + std::to_string(h.layout.worker_count) + " workers; expected θ " + std::to_string(expected.theta_count) +
           ", φ " + std::to_string(expected.phi_count) + ", " + std::to_string(expected.worker_count) + " workers)");
  if (h.total_bytes != size || offsets_of(expected).total != size) refuse("segment size does not match its layout");
  return ParameterStore(std::move(mapping), expected, false, job_id);
}

ParameterStore::ParameterStore(std::unique_ptr<Mapping> mapping, const StoreLayout& layout, bool owner, std::string job_id)
    : mapping_(std::move(mapping)), layout_(layout), owner_(owner), job_id_(std::move(job_id)) {}

ParameterStore::ParameterStore(ParameterStore&&) noexcept = default;
ParameterStore& ParameterStore::operator=(ParameterStore&&) noexcept = default;

ParameterStore::~ParameterStore() {
  if (mapping_ && owner_) bip::shared_memory_object::remove(("quadcrl." + job_id_).c_str());
}

std::atomic<std::int64_t>& ParameterStore::env_steps() { return mapping_->header().env_steps; }
std::atomic<std::int64_t>& ParameterStore::updates() { return mapping_->header().updates; }
std::atomic<std::int64_t>& ParameterStore::version() { return mapping_->header().version; }

void ParameterStore::request_stop() { mapping_->header().stop.store(1, std::memory_order_release); }
bool ParameterStore::stop_requested() const { return mapping_->header().stop.load(std::memory_order_acquire) != 0; }

WorkerSlot& ParameterStore::slot(int worker) {
  if (worker < 0 || worker >= layout_.worker_count) throw std::out_of_range("parameter store: no worker slot " + std::to_string(worker));
  return *reinterpret_cast<WorkerSlot*>(mapping_->base() + offsets_of(layout_).slots + worker * sizeof(WorkerSlot));
}

SyncControl& ParameterStore::sync_control() { return mapping_->header().sync; }

std::span<double> ParameterStore::sync_buffer(int worker) {
  if (worker < 0 || worker >= layout_.worker_count) throw std::out_of_range("parameter store: no sync buffer " + std::to_string(worker));
  const std::size_t size = static_cast<std::size_t>(layout_.sync_buffer_size);
  return {reinterpret_cast<double*>(mapping_->base() + offsets_of(layout_).sync) + worker * size, size};
}

void ParameterStore::read_theta(std::span<float> out) const {
  copy_out(floats(mapping_->base(), offsets_of(layout_).theta, layout_.theta_count), out);
}
void ParameterStore::read_phi(std::span<float> out) const {
  copy_out(floats(mapping_->base(), offsets_of(layout_).phi, layout_.phi_count), out);
}
void ParameterStore::write_theta(std::span<const float> v) {
  copy_in(floats(mapping_->base(), offsets_of(layout_).theta, layout_.theta_count), v);
}
void ParameterStore::write_phi(std::span<const float> v) {
  copy_in(floats(mapping_->base(), offsets_of(layout_).phi, layout_.phi_count), v);
}
void ParameterStore::add_theta(std::span<const float> d, Accumulate mode) {
  accumulate(floats(mapping_->base(), offsets_of(layout_).theta, layout_.theta_count), d, mode);
}
void ParameterStore::add_phi(std::span<const float> d, Accumulate mode) {
  accumulate(floats(mapping_->base(), offsets_of(layout_).phi, layout_.phi_count), d, mode);
}

ParameterStore::StatisticsView ParameterStore::statistics_copy(int which) {
  char* statistics = mapping_->base() + offsets_of(layout_).statistics;
  double* first = reinterpret_cast<double*>(statistics + align_up(sizeof(Statistics))) + which * statistics_copy_doubles(layout_);
  const auto d = static_cast<std::size_t>(layout_.statistics_size);
  return {first, {first + 1, d}, {first + 1 + d, d}};
}

ParameterStore::StatisticsView ParameterStore::lock_statistics() {
  auto& statistics = *reinterpret_cast<Statistics*>(mapping_->base() + offsets_of(layout_).statistics);
  const int rc = ::pthread_mutex_lock(&statistics.mutex);
  // EOWNERDEAD: the holder died; what it left half-merged is in the scratch copy, which is
  // about to be overwritten, and the committed copy is whole.
  if (rc == EOWNERDEAD) ::pthread_mutex_consistent(&statistics.mutex);
  else if (rc != 0) throw std::system_error(rc, std::generic_category(), "lock the statistics of " + segment_name(job_id_));
  const StatisticsView committed = statistics_copy(statistics.committed), scratch = statistics_copy(1 - statistics.committed);
  std::copy_n(committed.count, statistics_copy_doubles(layout_), scratch.count);
  return scratch;
}

void ParameterStore::unlock_statistics(bool commit) {
  auto& statistics = *reinterpret_cast<Statistics*>(mapping_->base() + offsets_of(layout_).statistics);
  if (commit) {
    faults::crash_point(faults::CrashPoint::kStatisticsLock);
    statistics.committed = 1 - statistics.committed;
  }
  ::pthread_mutex_unlock(&statistics.mutex);
}

void ParameterStore::publish(const MetricsRecord& record) {
  if (writer_pid_ != ::getpid()) {  // first publish, or in a forked child
    writer_pid_ = ::getpid();
    writer_start_ticks_ = process_start_ticks(writer_pid_);
  }
  RecordWords words{};
  std::memcpy(words.data(), &record, sizeof record);
  SegmentHeader& h = mapping_->header();
  // A writer killed between taking its ticket and the odd store below (two instructions,
  // no crash point) would still stall the drain at that ticket: nothing names it yet.
  const std::int64_t ticket = h.ring_head.fetch_add(1, std::memory_order_relaxed);
  auto* entry = reinterpret_cast<RingEntry*>(mapping_->base() + offsets_of(layout_).ring) + ticket % layout_.metrics_capacity;
  entry->writer_pid.store(writer_pid_, std::memory_order_relaxed);
  entry->writer_start_ticks.store(writer_start_ticks_, std::memory_order_relaxed);
  entry->sequence.store(2 * ticket + 1, std::memory_order_release);
  // Release stores: a reader that sees one of these words sees the odd value above too.
  for (std::size_t i = 0; i < kRecordWords; ++i) {
    if (i == kRecordWords / 2) faults::crash_point(faults::CrashPoint::kMetricsRingWrite);
    entry->words[i].store(words[i], std::memory_order_release);
  }
  entry->sequence.store(2 * ticket + 2, std::memory_order_release);
}

namespace {

// The record of `ticket` as complete in `entry`, or nullopt if the entry changed meanwhile.
std::optional<MetricsRecord> copy_record(const RingEntry& entry, std::int64_t complete) {
  RecordWords words;
  // Acquire loads keep the second look at the sequence after them.
  for (std::size_t i = 0; i < kRecordWords; ++i) words[i] = entry.words[i].load(std::memory_order_acquire);
  if (entry.sequence.load(std::memory_order_relaxed) != complete) return std::nullopt;
  MetricsRecord record;
  std::memcpy(static_cast<void*>(&record), words.data(), sizeof record);  // trivially copyable (static_assert)
  return record;
}

bool writer_died(const RingEntry& entry) {
  return !process_alive(entry.writer_pid.load(std::memory_order_relaxed), entry.writer_start_ticks.load(std::memory_order_relaxed));
}

}  // namespace

bool ParameterStore::drain_one(MetricsRecord& out, std::int64_t& dropped) {
  SegmentHeader& h = mapping_->header();
  auto* ring = reinterpret_cast<RingEntry*>(mapping_->base() + offsets_of(layout_).ring);
  for (;;) {
    const RingEntry& entry = ring[read_cursor_ % layout_.metrics_capacity];
    const std::int64_t being_written = 2 * read_cursor_ + 1;
    const std::int64_t before = entry.sequence.load(std::memory_order_acquire);
    if (before < being_written) return false;  // not written yet
    if (before == being_written) {
      if (!writer_died(entry)) return false;  // still being written
      ++dropped;  // torn for good: its writer died half-way
      ++read_cursor_;
      continue;
    }
    if (before == being_written + 1) {
      if (const std::optional<MetricsRecord> record = copy_record(entry, before)) {
        out = *record;
        ++read_cursor_;
        return true;
      }
    }
    // Overwritten by a later lap: skip to the oldest record still in the ring.
    const std::int64_t oldest = h.ring_head.load(std::memory_order_acquire) - layout_.metrics_capacity;
    const std::int64_t next = std::max(read_cursor_ + 1, oldest);
    dropped += next - read_cursor_;
    read_cursor_ = next;
  }
}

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
