// quadcrld's job table: every job it was given, its state and where it stands, persisted as
// JSON (STATE_DIRECTORY/jobs.json, written atomically after every state change) so that a
// restarted daemon knows what was running and resumes it. Not thread-safe: the daemon's loop
// owns the table; a save elsewhere writes its text().
//
// Lifecycle: queued → running → done | failed | cancelled. A running job whose daemon stops
// or dies goes back to queued and resumes from its last checkpoint.
#pragma once

#include <sys/types.h>

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "daemon/common/credentials.hpp"
#include "workers/jobs/training_job.hpp"

namespace quadcrl::daemon {

enum class JobState { kQueued, kRunning, kDone, kFailed, kCancelled };

const char* to_string(JobState state);
bool is_final(JobState state);

struct JobRecord {
  std::string id;
  workers::JobSpec spec;
  Credentials owner;  // who submitted it: its job process runs as them (docs/service.md, "Security")
  JobState state = JobState::kQueued;
  std::string error;  // why it failed
  double submitted_unix = 0, started_unix = 0, finished_unix = 0;
  int starts = 0;                 // runners started: 1 + resumes after daemon restarts
  bool cancel_requested = false;  // its process was told to stop, for good: it ends cancelled, even after a restart
  pid_t runner_pid = 0;           // while running, with its start time (core/process_identity.hpp)
  std::uint64_t runner_start_ticks = 0;
  // Progress, from the job's metrics.csv.
  std::int64_t env_steps = 0, updates = 0;
  double wall_s = 0, mean_return = 0, steps_per_s = 0;
};

nlohmann::json to_json(const JobRecord& job);
// Where the job stands, as status lists and watchers see it.
nlohmann::json progress_of(const JobRecord& job);

class JobTable {
 public:
  // Reads `path` if it exists; throws std::runtime_error naming the file if it is damaged.
  // Removes the temporary files of saves that a crash cut short.
  explicit JobTable(std::filesystem::path path);

  // A new queued job of `owner` with a fresh id, in memory (saved by whoever saves the table).
  JobRecord& add(const workers::JobSpec& spec, const Credentials& owner, double now_unix);
  // Takes back a job whose addition could not be saved; its id is used again if no job was
  // added after it.
  void withdraw(const std::string& id);
  JobRecord* find(const std::string& id);
  std::vector<JobRecord>& jobs() { return jobs_; }
  const std::filesystem::path& path() const { return path_; }
  // The table as its file holds it.
  std::string text() const;
  // Writes `text` to `path` atomically (write, fsync, rename); throws std::system_error
  // (ENOSPC, ...) and keeps the old file. Any thread: it touches no table.
  static void write(const std::filesystem::path& path, const std::string& text);
  void save() const { write(path_, text()); }

 private:
  std::filesystem::path path_;
  std::int64_t next_id_ = 1;
  std::vector<JobRecord> jobs_;
};

}  // namespace quadcrl::daemon
