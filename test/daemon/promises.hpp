// The promises the daemons make under crashes (docs/reliability.md), as checks that list what
// broke them — shared by the crash-point tests (which expect an empty list) and
// scripts/fault-soak (which counts them).
#pragma once

#include <sys/types.h>
#include <unistd.h>

#include <algorithm>
#include <cstdint>
#include <exception>
#include <filesystem>
#include <set>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "policy/checkpoint.hpp"
#include "test/daemon/process_helpers.hpp"

namespace quadcrl::test {

// Live processes (this one aside) whose environment holds `marker`: every process a daemon
// starts inherits its environment, so a unique variable finds what outlived it.
inline std::vector<pid_t> processes_carrying(const std::string& marker) {
  std::vector<pid_t> found;
  for (const auto& entry : std::filesystem::directory_iterator("/proc")) {
    const std::string name = entry.path().filename();
    if (name.find_first_not_of("0123456789") != std::string::npos || std::stoi(name) == ::getpid()) continue;
    if (file_text(entry.path() / "environ").find(marker) != std::string::npos) found.push_back(std::stoi(name));
  }
  return found;
}

// Those of `pids` that are not in `family`, described.
inline std::vector<std::string> strangers(const std::vector<pid_t>& pids, const std::vector<pid_t>& family = {}) {
  std::vector<std::string> found;
  for (pid_t pid : pids)
    if (std::find(family.begin(), family.end(), pid) == family.end())
      found.push_back("process " + std::to_string(pid) + " outlived its daemon");
  return found;
}

inline std::vector<std::string> leaked_processes(const std::string& marker) { return strangers(processes_carrying(marker)); }

// Shared-memory segments of the daemons with these pids (their names carry "d<pid>-").
inline std::vector<std::string> leaked_segments(const std::vector<pid_t>& daemons) {
  std::vector<std::string> found;
  for (const auto& entry : std::filesystem::directory_iterator("/dev/shm")) {
    const std::string name = entry.path().filename();
    for (pid_t pid : daemons)
      if (name.find(".d" + std::to_string(pid) + "-") != std::string::npos)
        found.push_back("segment " + name + " outlived its daemon");
  }
  return found;
}

// quadcrld's job folders against its records (STATE/records/ID.json, naming ID), once a
// daemon has started on them: every record with its folder and every folder with its record,
// nothing left aside by a submit or a forget that a crash cut short.
inline std::vector<std::string> table_disagreements(const std::filesystem::path& state) {
  std::vector<std::string> found;
  std::set<std::string> records, folders;
  if (std::filesystem::exists(state / "records"))
    for (const auto& entry : std::filesystem::directory_iterator(state / "records")) {
      const std::string name = entry.path().filename();
      if (name == ".last-id" || name.find(".json.tmp.") != std::string::npos) continue;  // a live daemon's save
      const std::string id = name.substr(0, name.size() - std::min<std::size_t>(name.size(), 5));
      if (!name.ends_with(".json"))
        found.push_back("records/" + name + " is no record");
      else if (nlohmann::json::parse(file_text(entry.path())).value("id", "") != id)
        found.push_back("records/" + name + " holds another job's record");
      else
        records.insert(id);
    }
  if (std::filesystem::exists(state / "jobs"))
    for (const auto& entry : std::filesystem::directory_iterator(state / "jobs")) {
      const std::string name = entry.path().filename();
      if (name.starts_with('.'))
        found.push_back("jobs/" + name + " is left aside");
      else
        folders.insert(name);
    }
  for (const std::string& id : records)
    if (!folders.count(id)) found.push_back("job " + id + " has a record but no folder");
  for (const std::string& id : folders)
    if (!records.count(id)) found.push_back("job folder " + id + " has no record");
  return found;
}

// A job's checkpoint.qcrl: present, intact (it loads, CRC checked), at least `min_updates`
// updates (what an earlier look saw: a checkpoint never goes back). Its updates go to `updates`.
inline std::vector<std::string> checkpoint_problems(const std::filesystem::path& job_dir, std::int64_t min_updates,
                                                    std::int64_t* updates = nullptr) {
  const std::filesystem::path path = job_dir / "checkpoint.qcrl";
  try {
    const policy::Checkpoint c = policy::load_checkpoint(path);
    if (updates) *updates = c.counters.updates;
    if (c.counters.updates < min_updates)
      return {path.string() + " went back from update " + std::to_string(min_updates) + " to " +
              std::to_string(c.counters.updates)};
    return {};
  } catch (const std::exception& e) {
    return {path.string() + ": " + e.what()};
  }
}

}  // namespace quadcrl::test
