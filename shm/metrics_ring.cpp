// The parameter store's metrics ring (ParameterStore::publish, drain_one): a bounded
// multi-producer ring of per-update records, each entry a seqlock of atomic words.
#include <algorithm>
#include <cstring>
#include <optional>

#include <unistd.h>

#include "core/process_identity.hpp"
#include "faults/crash_point.hpp"
#include "shm/parameter_store.hpp"
#include "shm/segment.hpp"

namespace quadcrl::shm {

using namespace segment;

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
  return !process_alive(entry.writer_pid.load(std::memory_order_relaxed),
                        entry.writer_start_ticks.load(std::memory_order_relaxed));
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
      ++dropped;                              // torn for good: its writer died half-way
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

}  // namespace quadcrl::shm
