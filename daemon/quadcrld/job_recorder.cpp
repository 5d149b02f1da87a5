#include "daemon/quadcrld/job_recorder.hpp"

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

std::vector<std::filesystem::path> JobRecorder::remove_staged() {
  std::vector<std::filesystem::path> removed;
  std::error_code error;
  for (const auto& entry : std::filesystem::directory_iterator(state_dir_ / "jobs", error)) {
    const std::string name = entry.path().filename();
    if ((name.starts_with(kStagedPrefix) || name.starts_with(kForgottenPrefix)) &&
        std::filesystem::remove_all(entry.path(), error) > 0)
      removed.push_back(entry.path());
  }
  return removed;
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
  if (unsaved_ && !saving_) start_save();
}

void JobRecorder::record_submit(const workers::JobSpec& spec, const Credentials& owner, Recorded done) {
  const JobRecord& job = table_.add(spec, owner, wall_clock_s());
  unrecorded_.insert(job.id);
  waiting_.push_back({job.id, to_json(spec).dump(1) + "\n", std::move(done)});
  if (!saving_) start_save();
}

void JobRecorder::forget(const std::string& id, Saved done) {
  if (!forgetting_.insert(id).second) {
    done(ProtocolError("not_found", "no job " + id + " (it is being forgotten)"));
    return;
  }
  const std::filesystem::path jobs = table_.jobs_dir(), folder = jobs / id, aside = jobs / (std::string(kForgottenPrefix) + id);
  auto outcome = std::make_shared<Outcome>();
  disk_.post(
      [outcome, jobs, folder, aside, last_id = table_.last_id()] {
        try {
          JobTable::write_last_id(jobs, last_id);
          if (std::filesystem::exists(folder)) policy::commit_file(folder, aside);
        } catch (const std::system_error& e) {
          *outcome = {false, e.code().default_error_condition().value(), e.what()};
          return;
        }
        std::error_code ignored;  // what stays is removed at the next start
        std::filesystem::remove_all(aside, ignored);
      },
      [this, outcome, id, done = std::move(done)] {
        forgetting_.erase(id);
        if (!outcome->ok) {
          done(unrecorded_error(state_dir_, outcome->error, outcome->what));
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

void JobRecorder::start_save() {
  saving_ = true;
  auto batch = std::make_shared<Batch>();
  batch->submits = std::move(waiting_);
  batch->waiters = std::move(waiters_);
  waiting_.clear();
  waiters_.clear();
  struct Staged {
    std::filesystem::path folder, named;
    std::string spec, record;
  };
  std::vector<Staged> staged;
  for (const Submit& s : batch->submits)
    staged.push_back(
        {staged_folder(state_dir_, s.id), table_.jobs_dir() / s.id, s.spec_text, JobTable::record_text(*table_.find(s.id))});
  const std::filesystem::path jobs = table_.jobs_dir();
  auto records = changed_records();
  batch->changed = std::move(dirty_);
  dirty_.clear();
  auto outcome = std::make_shared<Outcome>();
  disk_.post(
      [outcome, staged = std::move(staged), records = std::move(records), jobs] {
        std::error_code ignored;
        try {
          for (const auto& [id, text] : records) {
            std::filesystem::create_directories(jobs / id);  // a folder a user removed
            JobTable::write_record(jobs / id, text);
          }
          for (const Staged& s : staged) {
            std::filesystem::remove_all(s.folder);
            std::filesystem::create_directory(s.folder);
            policy::write_file_atomically(s.folder / "spec.json", s.spec);
            JobTable::write_record(s.folder, s.record);
          }
          // Each rename records its job; the directory's fsync makes them last.
          for (const Staged& s : staged) policy::commit_file(s.folder, s.named);
        } catch (const std::system_error& e) {
          for (const Staged& s : staged) {
            std::filesystem::remove_all(s.folder, ignored);
            std::filesystem::remove_all(s.named, ignored);  // told it failed: it must not come back
          }
          *outcome = {false, e.code().default_error_condition().value(), e.what()};
        }
      },
      [this, outcome, batch] { saved(*outcome, *batch); });
}

void JobRecorder::saved(const Outcome& outcome, Batch& batch) {
  saving_ = false;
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
  if ((!dirty_.empty() && !unsaved_) || !waiting_.empty() || !waiters_.empty()) start_save();
}

bool JobRecorder::save_before_exit() {
  disk_.drain();
  try {
    for (const auto& [id, text] : changed_records()) JobTable::write_record(table_.jobs_dir() / id, text);
  } catch (const std::exception& e) {
    log_.error(std::string("could not save the job table: ") + e.what());
    return false;
  }
  dirty_.clear();
  return true;
}

}  // namespace quadcrl::daemon
