#include "daemon/quadcrld/job_recorder.hpp"

#include <cerrno>
#include <memory>
#include <system_error>

#include "core/clock.hpp"
#include "policy/io/atomic_file.hpp"

namespace quadcrl::daemon {

namespace {

constexpr std::string_view kStagedPrefix = ".submit-";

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
};

JobRecorder::JobRecorder(const std::filesystem::path& state_dir, Log& log)
    : state_dir_(state_dir),
      log_(log),
      table_((std::filesystem::create_directories(state_dir / "jobs"), state_dir / "jobs.json")) {}

std::filesystem::path JobRecorder::staged_folder(const std::filesystem::path& state_dir, const std::string& id) {
  return state_dir / "jobs" / (std::string(kStagedPrefix) + id);
}

std::vector<std::filesystem::path> JobRecorder::remove_staged() {
  std::vector<std::filesystem::path> removed;
  std::error_code error;
  for (const auto& entry : std::filesystem::directory_iterator(state_dir_ / "jobs", error))
    if (entry.path().filename().string().starts_with(kStagedPrefix) && std::filesystem::remove_all(entry.path(), error) > 0)
      removed.push_back(entry.path());
  return removed;
}

void JobRecorder::changed() {
  dirty_ = true;
  if (!saving_) start_save();
}

void JobRecorder::when_saved(Saved done) {
  waiters_.push_back(std::move(done));
  changed();
}

void JobRecorder::retry() {
  if (unsaved_ && !saving_) start_save();
}

void JobRecorder::record_submit(const workers::JobSpec& spec, const Credentials& owner, Recorded done) {
  const JobRecord& job = table_.add(spec, owner, wall_clock_s());
  unrecorded_.insert(job.id);
  waiting_.push_back({job.id, to_json(spec).dump(1) + "\n", std::move(done)});
  changed();
}

void JobRecorder::start_save() {
  saving_ = true;
  dirty_ = false;
  auto submits = std::make_shared<std::vector<Submit>>(std::move(waiting_));
  auto waiters = std::make_shared<std::vector<Saved>>(std::move(waiters_));
  waiting_.clear();
  waiters_.clear();
  auto outcome = std::make_shared<Outcome>();
  std::vector<std::pair<std::filesystem::path, std::string>> folders;  // staged folder, spec.json
  for (const Submit& s : *submits) folders.emplace_back(staged_folder(state_dir_, s.id), s.spec_text);
  const std::filesystem::path jobs = state_dir_ / "jobs", table = table_.path();
  std::string text = table_.text();
  disk_.post(
      [outcome, folders = std::move(folders), jobs, table, text = std::move(text)] {
        try {
          for (const auto& [folder, spec] : folders) {
            std::filesystem::remove_all(folder);
            std::filesystem::create_directory(folder);
            policy::write_file_atomically(folder / "spec.json", spec);
          }
          JobTable::write(table, text);
        } catch (const std::system_error& e) {
          std::error_code ignored;
          for (const auto& [folder, spec] : folders) std::filesystem::remove_all(folder, ignored);
          *outcome = {false, e.code().default_error_condition().value(), e.what(), {}};
          return;
        }
        for (const auto& [folder, spec] : folders) {
          std::error_code error;
          const std::filesystem::path named = jobs / folder.filename().string().substr(kStagedPrefix.size());
          std::filesystem::rename(folder, named, error);
          if (error)
            outcome->warnings.push_back(named.filename().string() + ": its folder stays unnamed (" + error.message() +
                                        "); the job creates it when it starts");
        }
      },
      [this, outcome, submits, waiters] { saved(*outcome, *submits, *waiters); });
}

void JobRecorder::saved(const Outcome& outcome, std::vector<Submit>& submits, std::vector<Saved>& waiters) {
  saving_ = false;
  for (const std::string& warning : outcome.warnings) log_.warning("job " + warning);
  if (outcome.ok) {
    if (unsaved_) log_.info("the job table is saved again");
    unsaved_ = false;
  } else {
    // Kept in memory; every tick tries again. The previous file stays intact.
    if (!unsaved_) log_.error("could not save the job table (no job starts until it is saved): " + outcome.what);
    unsaved_ = true;
    for (auto s = submits.rbegin(); s != submits.rend(); ++s) table_.withdraw(s->id);
  }
  for (Submit& s : submits) {
    unrecorded_.erase(s.id);
    if (outcome.ok)
      s.done(s.id, std::nullopt);
    else
      s.done("", unrecorded_error(state_dir_, outcome.error, outcome.what));
  }
  for (Saved& done : waiters) {
    if (outcome.ok)
      done(std::nullopt);
    else
      done(unrecorded_error(state_dir_, outcome.error, outcome.what));
  }
  if (dirty_ || !waiting_.empty() || !waiters_.empty()) start_save();
}

bool JobRecorder::save_before_exit() {
  disk_.drain();
  if (!unsaved_ && !dirty_) return true;
  try {
    table_.save();
  } catch (const std::exception& e) {
    log_.error(std::string("could not save the job table: ") + e.what());
    return false;
  }
  return true;
}

}  // namespace quadcrl::daemon
