#include "daemon/quadcrld/job_recorder.hpp"

#include <algorithm>
#include <cerrno>
#include <memory>
#include <system_error>

#include "core/clock.hpp"
#include "policy/io/atomic_file.hpp"

namespace quadcrl::daemon {

namespace {

constexpr std::string_view kStagedPrefix = ".submit-";
constexpr std::string_view kForgottenPrefix = ".forget-";

// A change the table could not record, as the client is told: disk_full when the disk is
// (ENOSPC, EDQUOT), io_error otherwise.
ProtocolError unrecorded_error(const std::filesystem::path& state_dir, int error, const std::string& what) {
  return ProtocolError(error == ENOSPC || error == EDQUOT ? "disk_full" : "io_error",
                       "cannot record the change in " + state_dir.string() + ": " + what);
}

}  // namespace

// What a save on the disk thread did: nothing here is the loop's.
struct JobRecorder::Outcome {
  bool ok = true;
  int error = 0;
  std::string what;
  std::vector<std::string> warnings;

  static Outcome failed(const std::system_error& e) { return {false, e.code().default_error_condition().value(), e.what(), {}}; }
};

// What one save carries, kept for the loop's half.
struct JobRecorder::Batch {
  std::vector<Submit> submits;
  std::vector<Saved> waiters;
  std::set<std::string> changed;  // saved again if the save fails
};

JobRecorder::JobRecorder(const std::filesystem::path& state_dir, Log& log)
    : state_dir_(state_dir), log_(log), table_(state_dir) {}

std::filesystem::path JobRecorder::staged_folder(const std::filesystem::path& state_dir, const std::string& id) {
  return state_dir / "jobs" / (std::string(kStagedPrefix) + id);
}

// A folder set aside follows its record: a submit's whose record was written (the daemon died
// before the rename) takes its name, a forget's whose record is still there (it died before
// removing it) takes its name back; the others are removed.
void JobRecorder::settle_folders_aside() {
  std::error_code error;
  for (const auto& entry : std::filesystem::directory_iterator(table_.jobs_dir(), error)) {
    const std::string name = entry.path().filename();
    const std::string_view prefix = name.starts_with(kStagedPrefix) ? kStagedPrefix : kForgottenPrefix;
    if (!name.starts_with(prefix)) continue;
    const std::string id = name.substr(prefix.size());
    const std::filesystem::path named = table_.jobs_dir() / id;
    std::error_code failed;
    if (table_.find(id) && !std::filesystem::exists(named)) {
      std::filesystem::rename(entry.path(), named, failed);
      log_.warning("job " + id + ": its folder, left aside by the previous daemon, takes its name again" +
                   (failed ? " — it cannot: " + failed.message() : std::string()));
    } else if (std::filesystem::remove_all(entry.path(), failed) > 0) {
      log_.warning("removed " + entry.path().string() + ": left aside by a " + (prefix == kStagedPrefix ? "submit" : "forget") +
                   " the previous daemon did not finish");
    }
  }
}

bool JobRecorder::has_changes() const {
  return std::any_of(dirty_.begin(), dirty_.end(), [&](const std::string& id) { return !forgetting_.count(id); });
}

void JobRecorder::changed(const JobRecord& job) {
  dirty_.insert(job.id);
  if (!saving_) start_save();
}

void JobRecorder::when_saved(const JobRecord& job, Saved done) {
  waiters_.push_back(std::move(done));
  changed(job);
}

void JobRecorder::retry() {
  if (unsaved_ && !saving_ && has_changes()) start_save();
}

void JobRecorder::record_submit(const workers::JobSpec& spec, const Credentials& owner, Recorded done) {
  const JobRecord& job = table_.add(spec, owner, wall_clock_s());
  unrecorded_.insert(job.id);
  waiting_.push_back({job.id, to_json(spec).dump(1) + "\n", std::move(done)});
  if (!saving_) start_save();
}

// The job is gone once its record is: the folder is set aside first (and set back if the
// record cannot be removed), then removed.
void JobRecorder::forget(const std::string& id, Saved done) {
  if (!forgetting_.insert(id).second) {
    done(ProtocolError("not_found", "no job " + id + " (it is being forgotten)"));
    return;
  }
  const std::filesystem::path folder = table_.jobs_dir() / id, aside = table_.jobs_dir() / (std::string(kForgottenPrefix) + id),
                              records = table_.records_dir(), record = JobTable::record_file(records, id);
  auto outcome = std::make_shared<Outcome>();
  disk_.post(
      [outcome, folder, aside, records, record, last_id = table_.last_id()] {
        std::error_code ignored;
        bool set_aside = false;
        try {
          JobTable::write_last_id(records, last_id);
          if (std::filesystem::exists(folder)) {
            std::filesystem::rename(folder, aside);
            set_aside = true;
          }
          policy::remove_file_durably(record);
        } catch (const std::system_error& e) {  // filesystem_error too
          if (set_aside && std::filesystem::exists(record)) std::filesystem::rename(aside, folder, ignored);
          *outcome = Outcome::failed(e);
          return;
        }
        std::filesystem::remove_all(aside, ignored);  // what stays is removed at the next start
      },
      [this, outcome, id, done = std::move(done)] {
        forgetting_.erase(id);
        if (!outcome->ok) {
          done(unrecorded_error(state_dir_, outcome->error, outcome->what));
          if (!saving_ && has_changes()) start_save();  // a change of the job held back meanwhile
          return;
        }
        table_.erase(id);
        dirty_.erase(id);
        done(std::nullopt);
      });
}

std::vector<std::pair<std::string, std::string>> JobRecorder::changed_records() const {
  std::vector<std::pair<std::string, std::string>> records;
  for (const std::string& id : dirty_)
    if (const JobRecord* job = table_.find(id); job && !unrecorded_.count(id) && !forgetting_.count(id))
      records.emplace_back(id, JobTable::record_text(*job));
  return records;
}

// A submit's folder is written aside with its spec, then its record — which records the job —
// then the folder takes its name. A save that fails leaves no record of its submits.
void JobRecorder::start_save() {
  saving_ = true;
  auto batch = std::make_shared<Batch>();
  batch->submits = std::move(waiting_);
  batch->waiters = std::move(waiters_);
  waiting_.clear();
  waiters_.clear();
  struct Staged {
    std::string id;
    std::filesystem::path folder, named;
    std::string spec, record;
  };
  std::vector<Staged> staged;
  for (const Submit& s : batch->submits)
    staged.push_back({s.id, staged_folder(state_dir_, s.id), table_.jobs_dir() / s.id, s.spec_text,
                      JobTable::record_text(*table_.find(s.id))});
  auto records = changed_records();
  for (const auto& [id, text] : records) {  // written now; a forgotten job's change waits for its forget
    batch->changed.insert(id);
    dirty_.erase(id);
  }
  auto outcome = std::make_shared<Outcome>();
  disk_.post(
      [outcome, staged = std::move(staged), records = std::move(records), records_dir = table_.records_dir()] {
        std::error_code ignored;
        try {
          for (const Staged& s : staged) {
            std::filesystem::remove_all(s.folder);
            std::filesystem::create_directory(s.folder);
            policy::write_file_atomically(s.folder / "spec.json", s.spec);
          }
          for (const auto& [id, text] : records) JobTable::write_record(records_dir, id, text);
          for (const Staged& s : staged) JobTable::write_record(records_dir, s.id, s.record);
        } catch (const std::system_error& e) {
          for (const Staged& s : staged) {  // told it failed: it must not come back
            std::filesystem::remove(JobTable::record_file(records_dir, s.id), ignored);
            std::filesystem::remove_all(s.folder, ignored);
          }
          *outcome = Outcome::failed(e);
          return;
        }
        for (const Staged& s : staged) {
          try {
            policy::commit_file(s.folder, s.named);
          } catch (const std::system_error& e) {
            outcome->warnings.push_back(s.id + ": its folder stays aside (" + e.what() + "); the next start names it");
          }
        }
      },
      [this, outcome, batch] { saved(*outcome, *batch); });
}

void JobRecorder::saved(const Outcome& outcome, Batch& batch) {
  saving_ = false;
  for (const std::string& warning : outcome.warnings) log_.warning("job " + warning);
  if (outcome.ok) {
    if (unsaved_) log_.info("the job table is saved again");
    unsaved_ = false;
  } else {
    // Kept in memory; every tick tries again. The previous records stay intact.
    if (!unsaved_) log_.error("could not save the job table (no job starts until it is saved): " + outcome.what);
    unsaved_ = true;
    dirty_.merge(batch.changed);
    for (auto s = batch.submits.rbegin(); s != batch.submits.rend(); ++s) table_.withdraw(s->id);
  }
  for (Submit& s : batch.submits) {
    unrecorded_.erase(s.id);
    if (outcome.ok)
      s.done(s.id, std::nullopt);
    else
      s.done("", unrecorded_error(state_dir_, outcome.error, outcome.what));
  }
  for (Saved& done : batch.waiters) {
    if (outcome.ok)
      done(std::nullopt);
    else
      done(unrecorded_error(state_dir_, outcome.error, outcome.what));
  }
  // After a failure the changes wait for retry(); a submit or a waiter is told at once.
  if ((has_changes() && !unsaved_) || !waiting_.empty() || !waiters_.empty()) start_save();
}

bool JobRecorder::save_before_exit() {
  disk_.drain();
  try {
    for (const auto& [id, text] : changed_records()) JobTable::write_record(table_.records_dir(), id, text);
  } catch (const std::exception& e) {
    log_.error(std::string("could not save the job table: ") + e.what());
    return false;
  }
  dirty_.clear();
  return true;
}

}  // namespace quadcrl::daemon
