// The job's checkpoint.qcrl: written atomically every `checkpoint_every` updates, when
// asked (RunSignals::checkpoint_now) and at the end, keeping `keep_checkpoints` versions
// (policy/checkpoint.hpp). Saving is a file write of the parameters: milliseconds, so it
// runs on the runner's thread. Not thread-safe.
#pragma once

#include <filesystem>
#include <functional>
#include <optional>

#include "policy/checkpoint.hpp"
#include "workers/supervision/update_schedule.hpp"

namespace quadcrl::workers {

class Checkpointer {
 public:
  // `updates`: the count the job starts from. Removes what checkpoint writes killed half-way
  // left beside `path` (their temporary files).
  Checkpointer(std::filesystem::path path, int every, int keep, std::int64_t updates);

  // When the schedule (`updates`: the newest drained count) or `asked` calls for
  // one, saves what `snapshot` returns; nullopt (no consistent copy now) skips this one.
  // Throws std::system_error when the file cannot be written.
  void save_if_due(std::int64_t updates, bool asked, const std::function<std::optional<policy::Checkpoint>()>& snapshot);
  void save(const policy::Checkpoint& state) const;
  const std::filesystem::path& path() const { return path_; }

 private:
  const std::filesystem::path path_;
  const int keep_;
  UpdateSchedule schedule_;
};

}  // namespace quadcrl::workers
