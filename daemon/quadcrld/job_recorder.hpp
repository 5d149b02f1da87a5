// quadcrld's job table on disk: every change of a job's record is saved by a thread of its
// own (daemon/common/work_queue.hpp), so an fsync on a slow disk never stalls the loop. Saves
// coalesce: at most one is in flight; the records changed meanwhile go with the next one,
// and a save writes only the records that changed.
//
// A submitted job is recorded before its client is told: its folder (spec.json) is written
// aside, its record (STATE/records/job-N.json) written, and only then the folder moved to its
// name — so a job folder never has its name without its record, and a submit that cannot be
// recorded leaves nothing behind (no folder, no record, no id used). Until then the job is in
// the table but not yet recorded(): the daemon neither shows nor starts it. A forgotten job's
// folder is moved aside, its record removed, then the folder.
//
// When a save fails the previous records stay intact, unsaved() holds, and retry() (each
// tick) saves again. Not thread-safe: the daemon's loop owns the recorder.
#pragma once

#include <filesystem>
#include <functional>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include "daemon/common/credentials.hpp"
#include "daemon/common/json_lines.hpp"
#include "daemon/common/log.hpp"
#include "daemon/common/work_queue.hpp"
#include "daemon/quadcrld/job_table.hpp"

namespace quadcrl::daemon {

class JobRecorder {
 public:
  // The new job's id, or why it could not be recorded (disk_full, io_error).
  using Recorded = std::function<void(const std::string& id, const std::optional<ProtocolError>& error)>;
  // Why a save failed (disk_full, io_error); none once it is on disk.
  using Saved = std::function<void(const std::optional<ProtocolError>& error)>;

  // Loads the records in STATE_DIR/jobs (throws std::runtime_error if one is damaged).
  JobRecorder(const std::filesystem::path& state_dir, Log& log);

  JobTable& table() { return table_; }
  // The job's record changed: it is saved soon.
  void changed(const JobRecord& job);
  // `done` runs once the job's record as it is now is on disk, or its save failed.
  void when_saved(const JobRecord& job, Saved done);
  // Adds a queued job and records it; `done` runs once it is on disk or refused.
  void record_submit(const workers::JobSpec& spec, const Credentials& owner, Recorded done);
  // Removes a finished job, its record and its folder; `done` runs once they are gone from
  // the job folders, or with why not (the job then stays).
  void forget(const std::string& id, Saved done);
  // False for a submitted job whose save is in flight.
  bool recorded(const std::string& id) const { return !unrecorded_.count(id); }
  // The last save failed: the records on disk are older than the table.
  bool unsaved() const { return unsaved_; }
  void retry();  // saves again if the last save failed
  int fd() const { return disk_.fd(); }
  void finish() { disk_.finish(); }  // when fd() is readable
  // For a daemon on its way out: waits for the save in flight, then saves what is left in
  // this thread. Returns whether the records on disk hold the table.
  bool save_before_exit();

  // Where submitted folders are written before the table records their jobs.
  static std::filesystem::path staged_folder(const std::filesystem::path& state_dir, const std::string& id);
  // Settles what a daemon that died left aside, half submitted or half forgotten (logged).
  void settle_folders_aside();

 private:
  struct Submit {
    std::string id, spec_text;
    Recorded done;
  };
  struct Outcome;
  struct Batch;
  void start_save();
  void saved(const Outcome& outcome, Batch& batch);
  std::vector<std::pair<std::string, std::string>> changed_records() const;  // id, text
  bool has_changes() const;  // a change to save (a job being forgotten keeps its for later)

  std::filesystem::path state_dir_;
  Log& log_;
  JobTable table_;
  WorkQueue disk_{"quadcrld-disk"};
  std::set<std::string> unrecorded_;
  std::set<std::string> dirty_;  // jobs changed since the save in flight began
  std::set<std::string> forgetting_;
  std::vector<Submit> waiting_;  // submits for the next save
  std::vector<Saved> waiters_;   // when_saved's, for the next save
  bool saving_ = false;
  bool unsaved_ = false;
};

}  // namespace quadcrl::daemon
