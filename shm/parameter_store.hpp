// The shared-memory parameter store of one training job: a POSIX shared-memory segment
// "quadcrl.<job-id>" (Boost.Interprocess), created owner-only (0600), that forked rollout
// workers map to share θ and φ HOGWILD-style.
//
// Segment layout (version kLayoutVersion), every part 64-byte aligned:
//   SegmentHeader  magic, layout version, sizes, creator pid and start time, and the job's
//                  atomic counters (env steps T, updates, parameter version);
//   WorkerSlot[n]  one per worker: pid, state, heartbeat, steps, episodes, last return,
//                  last error — written by that worker, read by the job runner;
//   MetricsRing    a bounded multi-producer ring of per-update records the runner drains;
//   Statistics     a count and two arrays of doubles, twice, behind a robust process-shared
//                  mutex (the running observation normaliser every worker merges its batches
//                  into; see with_statistics for what a holder's death leaves);
//   θ, φ           flat float arrays with exactly the layout of the learning core's vectors;
//   sync buffers   (sync mode) one array of doubles per worker for the allreduce of
//                  shm/sync_group.hpp, whose barrier lives in the header's SyncControl.
//
// Thread- and process-safety: counters and slot fields are std::atomic (lock-free, so they
// work across processes); θ and φ are accessed element-wise through std::atomic_ref —
// relaxed loads and stores (HOGWILD: concurrent adds may lose one another's increments but
// never tear a float) or, with Accumulate::kLossless, a compare-and-swap per element.
// A ParameterStore object itself is used by one thread, except that one thread may publish
// metrics while another drains them (the two share nothing of the object).
//
// Errors: std::system_error (with the segment name) for failed OS calls,
// std::runtime_error for a segment that exists but is of another layout or in use.
#pragma once

#include <atomic>
#include <cstdint>
#include <memory>
#include <span>
#include <string>

#include "shm/sync_control.hpp"

namespace quadcrl::shm {

inline constexpr std::uint32_t kLayoutVersion = 4;
inline constexpr int kMaxWorkers = 256;
inline constexpr std::size_t kErrorTextSize = 200;

// What the segment must hold; the creator and every attacher must agree on all of it.
struct StoreLayout {
  std::int64_t theta_count = 0;
  std::int64_t phi_count = 0;
  int worker_count = 1;
  int metrics_capacity = 1024;        // records in the ring
  int statistics_size = 0;            // doubles of shared running statistics (observation normaliser)
  std::int64_t sync_buffer_size = 0;  // doubles per worker for sync mode's allreduce (0: none)

  void validate() const;  // throws std::invalid_argument
  bool operator==(const StoreLayout&) const = default;
};

enum class WorkerState : std::int32_t { kEmpty = 0, kStarting, kRunning, kStopped, kFailed };

struct alignas(64) WorkerSlot {
  std::atomic<std::int32_t> pid{0};
  std::atomic<WorkerState> state{WorkerState::kEmpty};
  std::atomic<std::int64_t> heartbeat_ns{0};  // quadcrl::monotonic_ns() (core/clock.hpp) of the last sign of life
  std::atomic<std::int64_t> env_steps{0};
  std::atomic<std::int64_t> episodes{0};
  std::atomic<std::int64_t> updates{0};
  std::atomic<double> last_return{0.0};
  // Written by the worker before it sets state = kFailed; read only after that.
  char last_error[kErrorTextSize] = {};
};

struct MetricsRecord {
  std::int32_t worker = 0;
  std::int64_t env_steps = 0;  // global T after this update
  std::int64_t updates = 0;    // global updates after this update
  double mean_return = 0.0, mean_episode_s = 0.0, kl = 0.0, entropy = 0.0, value_loss = 0.0;
  double batch_steps = 0.0, batch_seconds = 0.0;
};

enum class Accumulate { kHogwild, kLossless };

class ParameterStore {
 public:
  // Creates the segment for `job_id` ([A-Za-z0-9_-], 1–64 characters), zero-filled, owned by
  // this process: the destructor removes it. A segment left by a dead creator (a crash) is
  // removed first; one whose creator still runs is refused.
  static ParameterStore create(const std::string& job_id, const StoreLayout& layout);
  // Maps an existing segment after checking magic, layout version and every size.
  static ParameterStore attach(const std::string& job_id, const StoreLayout& expected);
  // Removes the segment by name if present (for cleanup paths); returns whether it existed.
  static bool remove(const std::string& job_id);
  static std::string segment_name(const std::string& job_id);

  ParameterStore(ParameterStore&&) noexcept;
  ParameterStore& operator=(ParameterStore&&) noexcept;
  ~ParameterStore();

  const StoreLayout& layout() const { return layout_; }
  bool owner() const { return owner_; }

  // Counters of the job (relaxed: they are statistics, not synchronisation).
  std::atomic<std::int64_t>& env_steps();
  std::atomic<std::int64_t>& updates();
  std::atomic<std::int64_t>& version();  // bumped after every applied update
  // Asks every worker to finish its update and exit (checked between updates).
  void request_stop();
  bool stop_requested() const;
  WorkerSlot& slot(int worker);
  SyncControl& sync_control();
  std::span<double> sync_buffer(int worker);  // layout().sync_buffer_size doubles

  // θ and φ: copy out (element-wise relaxed loads), overwrite, or add a delta.
  void read_theta(std::span<float> out) const;
  void read_phi(std::span<float> out) const;
  void write_theta(std::span<const float> values);
  void write_phi(std::span<const float> values);
  void add_theta(std::span<const float> delta, Accumulate mode = Accumulate::kHogwild);
  void add_phi(std::span<const float> delta, Accumulate mode = Accumulate::kHogwild);

  // Runs `body(count, mean, m2)` on the shared statistics under their mutex (held briefly:
  // copy out or merge, nothing slow). The mutex is robust: a holder that dies (killed on a
  // lost heartbeat, say) does not block the others; the next locker takes it over. Its
  // half-done merge is rolled back, never seen: `body` works on a scratch copy of the
  // committed statistics, which becomes the committed one only once `body` returned (one
  // index store). A dead holder costs its own batch's merge, nothing else.
  template <class Body>
  void with_statistics(Body&& body) {
    StatisticsView scratch = lock_statistics();
    try {
      body(*scratch.count, scratch.mean, scratch.m2);
    } catch (...) {
      unlock_statistics(false);
      throw;
    }
    unlock_statistics(true);
  }

  // Metrics ring: any process publishes; one reader drains in order. A record overwritten
  // before it was drained (a reader too slow) is counted in `dropped`, and so is one whose
  // writer died half-way through it (it is skipped once that process is gone; until then
  // the drain waits for it).
  void publish(const MetricsRecord& record);
  bool drain_one(MetricsRecord& out, std::int64_t& dropped);

 private:
  struct Mapping;
  ParameterStore(std::unique_ptr<Mapping> mapping, const StoreLayout& layout, bool owner, std::string job_id);
  struct StatisticsView {
    double* count;
    std::span<double> mean, m2;
  };
  StatisticsView statistics_copy(int which);
  StatisticsView lock_statistics();  // the scratch copy, filled from the committed one
  void unlock_statistics(bool commit);

  std::unique_ptr<Mapping> mapping_;
  StoreLayout layout_;
  bool owner_ = false;
  std::string job_id_;
  std::int64_t read_cursor_ = 0;  // reader side of the ring
  std::int32_t writer_pid_ = 0;   // this process as a ring writer (refreshed after a fork)
  std::uint64_t writer_start_ticks_ = 0;
};

}  // namespace quadcrl::shm
