#include "daemon/quadcrld/job_table.hpp"

#include <unistd.h>

#include <algorithm>
#include <array>
#include <charconv>
#include <fstream>
#include <optional>
#include <stdexcept>
#include <string_view>
#include <utility>

#include "policy/io/atomic_file.hpp"

namespace quadcrl::daemon {

namespace {

constexpr std::array<const char*, 5> kStateNames{"queued", "running", "done", "failed", "cancelled"};

// Beside the job folders: the highest id given out, kept once its folder may be gone.
constexpr const char* kLastIdFile = ".last-id";

// N of a job folder's name job-N.
std::optional<std::int64_t> id_number(std::string_view name) {
  if (!name.starts_with("job-")) return std::nullopt;
  name.remove_prefix(4);
  std::int64_t n = 0;
  const auto [end, error] = std::from_chars(name.data(), name.data() + name.size(), n);
  if (error != std::errc() || end != name.data() + name.size() || n <= 0) return std::nullopt;
  return n;
}

JobState parse_state(const std::string& name) {
  for (std::size_t k = 0; k < kStateNames.size(); ++k)
    if (name == kStateNames[k]) return static_cast<JobState>(k);
  throw std::runtime_error("unknown job state '" + name + "'");
}

JobRecord record_from_json(const nlohmann::json& j) {
  JobRecord r;
  r.id = j.at("id").get<std::string>();
  r.spec = workers::job_spec_from_json(j.at("spec"));
  // A table of a daemon before owners were recorded: its jobs run as the daemon, as then.
  r.owner = j.contains("owner") ? credentials_from_json(j.at("owner")) : Credentials{::geteuid(), ::getegid(), {}};
  r.state = parse_state(j.at("state").get<std::string>());
  r.error = j.value("error", "");
  r.submitted_unix = j.value("submitted_unix", 0.0);
  r.started_unix = j.value("started_unix", 0.0);
  r.finished_unix = j.value("finished_unix", 0.0);
  r.starts = j.value("starts", 0);
  r.cancel_requested = j.value("cancel_requested", false);
  r.runner_pid = j.value("runner_pid", 0);
  r.runner_start_ticks = j.value("runner_start_ticks", std::uint64_t{0});
  r.env_steps = j.value("env_steps", std::int64_t{0});
  r.updates = j.value("updates", std::int64_t{0});
  r.wall_s = j.value("wall_s", 0.0);
  r.mean_return = j.value("mean_return", 0.0);
  r.steps_per_s = j.value("steps_per_s", 0.0);
  return r;
}

}  // namespace

const char* to_string(JobState state) { return kStateNames[static_cast<std::size_t>(state)]; }

bool is_final(JobState s) { return s == JobState::kDone || s == JobState::kFailed || s == JobState::kCancelled; }

nlohmann::json to_json(const JobRecord& r) {
  return {{"id", r.id},
          {"spec", to_json(r.spec)},
          {"owner", to_json(r.owner)},
          {"state", to_string(r.state)},
          {"error", r.error},
          {"submitted_unix", r.submitted_unix},
          {"started_unix", r.started_unix},
          {"finished_unix", r.finished_unix},
          {"starts", r.starts},
          {"cancel_requested", r.cancel_requested},
          {"runner_pid", r.runner_pid},
          {"runner_start_ticks", r.runner_start_ticks},
          {"env_steps", r.env_steps},
          {"updates", r.updates},
          {"wall_s", r.wall_s},
          {"mean_return", r.mean_return},
          {"steps_per_s", r.steps_per_s}};
}

nlohmann::json progress_of(const JobRecord& j) {
  nlohmann::json out = nlohmann::json::object();
  for_each_progress_field(j, [&](std::string_view key, const auto& value) { out[std::string(key)] = value; });
  return out;
}

JobTable::JobTable(const std::filesystem::path& state_dir) : jobs_dir_(state_dir / "jobs"), records_dir_(state_dir / "records") {
  std::filesystem::create_directories(jobs_dir_);
  std::filesystem::create_directories(records_dir_);
  const std::filesystem::path old_table = state_dir / "jobs.json";
  policy::remove_abandoned_temporaries(old_table);
  if (std::filesystem::exists(old_table)) migrate(old_table);
  read_records();
}

// A daemon before one file per job kept them all in jobs.json: each record gets its file
// (unless a migration cut short wrote it already), then jobs.json goes.
void JobTable::migrate(const std::filesystem::path& old_table) {
  std::vector<JobRecord> records;
  std::int64_t next_id = 1;
  try {
    const nlohmann::json table = nlohmann::json::parse(std::ifstream(old_table));
    next_id = table.at("next_id").get<std::int64_t>();
    for (const nlohmann::json& j : table.at("jobs")) records.push_back(record_from_json(j));
  } catch (const std::exception& e) {
    throw std::runtime_error("job table " + old_table.string() + " is damaged (" + e.what() +
                             "); move it aside to start with an empty table");
  }
  for (const JobRecord& r : records) {
    std::filesystem::create_directories(jobs_dir_ / r.id);  // that daemon left it to the job's start
    if (!std::filesystem::exists(record_file(records_dir_, r.id))) write_record(records_dir_, r.id, record_text(r));
  }
  write_last_id(records_dir_, next_id - 1);
  policy::remove_file_durably(old_table);
}

void JobTable::read_records() {
  std::int64_t last = 0;
  std::ifstream last_id_file(records_dir_ / kLastIdFile);
  last_id_file >> last;
  for (const auto& entry : std::filesystem::directory_iterator(jobs_dir_))
    if (const auto number = id_number(entry.path().filename().string())) last = std::max(last, *number);  // a folder keeps its id
  policy::remove_abandoned_temporaries_in(records_dir_);  // a submit's first save cut short gave no id
  for (const auto& entry : std::filesystem::directory_iterator(records_dir_)) {
    const std::string name = entry.path().filename();
    const std::string id = name.substr(0, name.size() - std::min<std::size_t>(name.size(), 5));
    if (!name.ends_with(".json") || !id_number(id)) continue;  // .last-id, a live writer's temporary
    const std::filesystem::path file = entry.path();
    last = std::max(last, *id_number(id));
    try {
      jobs_.push_back(record_from_json(nlohmann::json::parse(std::ifstream(file))));
      if (jobs_.back().id != id) throw std::runtime_error("it names " + jobs_.back().id);
    } catch (const std::exception& e) {
      throw std::runtime_error("job record " + file.string() + " is damaged (" + e.what() +
                               "); move it aside to start without that job");
    }
  }
  std::sort(jobs_.begin(), jobs_.end(), [](const JobRecord& a, const JobRecord& b) { return id_number(a.id) < id_number(b.id); });
  next_id_ = last + 1;
}

JobRecord& JobTable::add(const workers::JobSpec& spec, const Credentials& owner, double now_unix) {
  JobRecord r;
  r.id = "job-" + std::to_string(next_id_++);
  r.spec = spec;
  r.owner = owner;
  r.submitted_unix = now_unix;
  jobs_.push_back(std::move(r));
  return jobs_.back();
}

void JobTable::withdraw_or_erase(const std::string& id, bool reuse_id) {
  std::erase_if(jobs_, [&](const JobRecord& r) { return r.id == id; });
  if (reuse_id && id == "job-" + std::to_string(next_id_ - 1)) --next_id_;
}

const JobRecord* JobTable::find(const std::string& id) const {
  const auto it = std::find_if(jobs_.begin(), jobs_.end(), [&](const JobRecord& r) { return r.id == id; });
  return it == jobs_.end() ? nullptr : &*it;
}

JobRecord* JobTable::find(const std::string& id) { return const_cast<JobRecord*>(std::as_const(*this).find(id)); }

std::string JobTable::record_text(const JobRecord& job) {
  // Replacing what is no UTF-8 rather than refusing it: a job's error is its process's text,
  // any bytes, and a record that cannot be written would stop the job's change being kept.
  return to_json(job).dump(1, ' ', false, nlohmann::json::error_handler_t::replace) + "\n";
}

void JobTable::write_record(const std::filesystem::path& records_dir, const std::string& id, const std::string& text) {
  policy::write_file_atomically(record_file(records_dir, id), text, faults::CrashPoint::kJobTableSave);
}

void JobTable::write_last_id(const std::filesystem::path& records_dir, std::int64_t last_id) {
  policy::write_file_atomically(records_dir / kLastIdFile, std::to_string(last_id) + "\n");
}

}  // namespace quadcrl::daemon
