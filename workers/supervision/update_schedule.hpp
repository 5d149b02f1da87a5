// "Every N updates" for the job runner's periodic work (checkpoints, evaluations): due once
// the newest drained update count reaches the next multiple of N after the last time it
// was done. Updates arrive in batches, so a multiple that was jumped over is done once,
// late, not repeated. A value type; not thread-safe.
#pragma once

#include <algorithm>
#include <cstdint>

namespace quadcrl::workers {

class UpdateSchedule {
 public:
  // `every` ≥ 1; `updates` is the count the job starts from (a resumed job continues).
  UpdateSchedule(int every, std::int64_t updates) : every_(every), next_(next_multiple(updates)) {}

  // `updates`: the newest drained count (−1: never due).
  bool due(std::int64_t updates) const { return updates >= next_; }
  // Done (or deliberately skipped) now: the next one is the next multiple after `updates`;
  // done before it was due (an out-of-turn checkpoint), the schedule stays as it was.
  void done(std::int64_t updates) { next_ = next_multiple(std::max(updates, next_ - 1)); }

 private:
  std::int64_t next_multiple(std::int64_t n) const { return (n / every_ + 1) * every_; }

  std::int64_t every_;
  std::int64_t next_;
};

}  // namespace quadcrl::workers
