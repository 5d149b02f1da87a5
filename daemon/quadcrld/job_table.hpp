// quadcrld's job table: every job it was given, its state and where it stands, each job's
// record kept in its own file (STATE/records/job-N.json, written atomically when that job
// changes), so that a change costs the same with ten jobs or ten thousand and a restarted
// daemon knows what was running and resumes it. The records are the daemon's alone: a job's
// folder (STATE/jobs/job-N) is handed to its owner, whose code must not be able to rewrite
// whom the job runs as. Not thread-safe: the daemon's loop owns the
// table; a save elsewhere writes record_text()s.
//
// Lifecycle: queued → running → done | failed | cancelled (→ forgotten: record and folder
// gone). A running job whose daemon stops or dies goes back to queued and resumes from its
// last checkpoint.
#pragma once

#include <sys/types.h>

#include <cstdint>
#include <filesystem>
#include <string>
#include <string_view>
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

// Where the job stands, as lists and watchers see it: `field(key, value)` for each field.
template <class Field>
void for_each_progress_field(const JobRecord& j, Field&& field) {
  field("job", std::string_view(j.id));
  field("state", std::string_view(to_string(j.state)));
  field("env_steps", j.env_steps);
  field("max_steps", j.spec.max_steps);
  field("max_seconds", j.spec.max_seconds);
  field("updates", j.updates);
  field("wall_s", j.wall_s);
  field("mean_return", j.mean_return);
  field("steps_per_s", j.steps_per_s);
}
nlohmann::json progress_of(const JobRecord& job);

class JobTable {
 public:
  // Reads the records in STATE/records; a table of an older daemon (STATE/jobs.json) is
  // moved into them first. Throws std::runtime_error naming a damaged file. Removes the temporary
  // files of saves that a crash cut short.
  explicit JobTable(const std::filesystem::path& state_dir);

  // A new queued job of `owner` with a fresh id, in memory (saved by whoever saves the table).
  JobRecord& add(const workers::JobSpec& spec, const Credentials& owner, double now_unix);
  // Takes back a job whose addition could not be saved; its id is used again if no job was
  // added after it.
  void withdraw(const std::string& id) { withdraw_or_erase(id, true); }
  // Drops a forgotten job (its folder is removed by whoever removes it); its id is not used again.
  void erase(const std::string& id) { withdraw_or_erase(id, false); }
  JobRecord* find(const std::string& id);
  const JobRecord* find(const std::string& id) const;
  std::vector<JobRecord>& jobs() { return jobs_; }
  const std::filesystem::path& jobs_dir() const { return jobs_dir_; }
  const std::filesystem::path& records_dir() const { return records_dir_; }
  // The highest id ever given out (ids are not used again once forgotten).
  std::int64_t last_id() const { return next_id_ - 1; }

  // A record as its file holds it.
  static std::string record_text(const JobRecord& job);
  static std::filesystem::path record_file(const std::filesystem::path& records_dir, const std::string& id) {
    return records_dir / (id + ".json");
  }
  // Writes a record atomically (write, fsync, rename); throws std::system_error (ENOSPC, ...)
  // and keeps the old file. Any thread: it touches no table.
  static void write_record(const std::filesystem::path& records_dir, const std::string& id, const std::string& text);
  // Keeps STATE/records/.last-id at `last_id`, for a forget that removes the highest id's record.
  static void write_last_id(const std::filesystem::path& records_dir, std::int64_t last_id);

 private:
  void read_records();
  void migrate(const std::filesystem::path& old_table);
  void withdraw_or_erase(const std::string& id, bool reuse_id);

  std::filesystem::path jobs_dir_, records_dir_;
  std::int64_t next_id_ = 1;
  std::vector<JobRecord> jobs_;  // by id
};

}  // namespace quadcrl::daemon
