#include "daemon/quadcrld/job_table.hpp"

#include <unistd.h>

#include <array>
#include <fstream>
#include <stdexcept>

#include "policy/io/atomic_file.hpp"

namespace quadcrl::daemon {

namespace {

constexpr std::array<const char*, 5> kStateNames{"queued", "running", "done", "failed", "cancelled"};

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
  return {{"job", j.id},
          {"state", to_string(j.state)},
          {"env_steps", j.env_steps},
          {"max_steps", j.spec.max_steps},
          {"max_seconds", j.spec.max_seconds},
          {"updates", j.updates},
          {"wall_s", j.wall_s},
          {"mean_return", j.mean_return},
          {"steps_per_s", j.steps_per_s}};
}

JobTable::JobTable(std::filesystem::path path) : path_(std::move(path)) {
  policy::remove_abandoned_temporaries(path_);  // jobs.json.tmp.<pid> of a writer that died mid-save
  std::ifstream in(path_);
  if (!in) return;  // a first start
  try {
    const nlohmann::json table = nlohmann::json::parse(in);
    next_id_ = table.at("next_id").get<std::int64_t>();
    for (const nlohmann::json& j : table.at("jobs")) jobs_.push_back(record_from_json(j));
  } catch (const std::exception& e) {
    throw std::runtime_error("job table " + path_.string() + " is damaged (" + e.what() +
                             "); move it aside to start with an empty table");
  }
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

void JobTable::withdraw(const std::string& id) {
  std::erase_if(jobs_, [&](const JobRecord& r) { return r.id == id; });
  if (id == "job-" + std::to_string(next_id_ - 1)) --next_id_;
}

JobRecord* JobTable::find(const std::string& id) {
  for (JobRecord& r : jobs_)
    if (r.id == id) return &r;
  return nullptr;
}

std::string JobTable::text() const {
  nlohmann::json table{{"version", 1}, {"next_id", next_id_}, {"jobs", nlohmann::json::array()}};
  for (const JobRecord& r : jobs_) table["jobs"].push_back(to_json(r));
  // Replacing what is no UTF-8 rather than refusing it: a job's error is its process's text,
  // any bytes, and a table that cannot be written would stop every job from starting.
  return table.dump(1, ' ', false, nlohmann::json::error_handler_t::replace) + "\n";
}

void JobTable::write(const std::filesystem::path& path, const std::string& text) {
  policy::write_file_atomically(path, text, faults::CrashPoint::kJobTableSave);
}

}  // namespace quadcrl::daemon
