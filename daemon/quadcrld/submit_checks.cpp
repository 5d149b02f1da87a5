#include "daemon/quadcrld/submit_checks.hpp"

#include <sys/stat.h>
#include <unistd.h>

#include <functional>
#include <stdexcept>
#include <system_error>

#include "daemon/common/json_lines.hpp"
#include "faults/crash_point.hpp"
#include "policy/checkpoint.hpp"
#include "policy/io/binary_io.hpp"
#include "sim/plugins/env_plugin.hpp"
#include "workers/demos/warm_start.hpp"
#include "workers/jobs/field_error.hpp"
#include "workers/jobs/hosts.hpp"

namespace quadcrl::daemon {

namespace {

// A file the spec names, opened as the client (the crash point: the window where a hung file
// system holds the vetting thread).
OwnedFd open_submitted(const Credentials& peer, const std::string& path) {
  faults::crash_point(faults::CrashPoint::kSubmitCheck);
  return open_as(peer, path);
}

// Checks what the first bytes of a file the spec names tell — opened as the client, read no
// further: the job process, running as the client, reads the whole file. `check` throws.
void check_file_head(const Credentials& peer, const std::string& field, const std::string& what, const std::string& path,
                     const std::function<void(const std::string&)>& check) {
  try {
    const OwnedFd file = open_submitted(peer, path);
    try {
      if (file_size(file) > policy::kMaxBinaryFileBytes) throw std::runtime_error("larger than 1 GiB");
      check(read_at(file, 0, policy::kCheckpointHeadBytes));
    } catch (const std::exception& e) {
      throw std::runtime_error(what + " " + path + ": " + e.what());
    }
  } catch (const std::exception& e) {
    throw ProtocolError("bad_field", "spec." + field + ": " + e.what());
  }
}

void check_resume(const Credentials& peer, const workers::JobSpec& spec) {
  check_file_head(peer, "resume", "checkpoint", spec.resume, [&](const std::string& head) {
    const std::string task = policy::checkpoint_task(head);
    if (task != spec.env.task) throw std::runtime_error("it was trained on '" + task + "'");
  });
}

void check_warm_start(const Credentials& peer, const workers::JobSpec& spec) {
  check_file_head(peer, "warm_start", "demonstrations", spec.warm_start,
                  [&](const std::string& head) { workers::check_warm_start_head(head, spec.env.task); });
}

// The hostfile, read as the client: its hosts must be names the job can run on.
void check_hostfile(const Credentials& peer, const std::string& path) {
  try {
    const OwnedFd file = open_submitted(peer, path);
    if (file_size(file) > workers::kMaxHostfileBytes) throw workers::FieldError("hostfile", path + " is larger than 1 MiB");
    workers::parse_hostfile(read_at(file, 0, static_cast<std::size_t>(file_size(file))), path);
  } catch (const workers::FieldError& e) {
    throw ProtocolError("bad_field", std::string("spec.") + e.what());
  } catch (const std::exception& e) {
    throw ProtocolError("bad_field", "spec.hostfile: " + path + ": " + e.what());
  }
}

// A plugin runs as its submitter when the daemon can act as them (it is root, or they are
// the daemon's user or root). A daemon that is not root would run another user's plugin as
// itself: it takes those only from --plugin-dir, files of its own user or root that no one
// else may change.
std::string vetted_task(const Credentials& peer, const std::string& task, const std::filesystem::path& plugin_dir) {
  if (!sim::is_plugin_task(task) || switches_to(peer) || peer.uid == ::geteuid() || peer.uid == 0) return task;
  // Appended, not a literal plus a temporary: GCC 12 warns falsely (-Wrestrict) on that.
  std::string refusal = "spec.task: this daemon is not root and runs plugins of other users only from its --plugin-dir ";
  refusal += plugin_dir.empty() ? std::string("(it has none)") : plugin_dir.string();
  std::error_code error;
  const std::filesystem::path library =
      std::filesystem::canonical(task.substr(std::string(sim::kPluginTaskPrefix).size()), error);
  struct stat st {};
  const bool vetted = !error && !plugin_dir.empty() && library.parent_path() == plugin_dir && ::stat(library.c_str(), &st) == 0 &&
                      S_ISREG(st.st_mode) && (st.st_uid == 0 || st.st_uid == ::geteuid()) && !(st.st_mode & (S_IWGRP | S_IWOTH));
  if (!vetted) throw ProtocolError("forbidden", refusal);
  // The job loads the file vetted here, not the path given: a link the client can re-point
  // (or a folder of theirs on the way) would otherwise swap the library before the job starts.
  return std::string(sim::kPluginTaskPrefix) + library.string();
}

}  // namespace

workers::JobSpec vetted_spec(const Credentials& peer, const workers::JobSpec& submitted,
                             const std::filesystem::path& plugin_dir) {
  workers::JobSpec spec = submitted;
  spec.env.task = vetted_task(peer, spec.env.task, plugin_dir);
  if (!spec.resume.empty()) check_resume(peer, spec);
  if (!spec.warm_start.empty()) check_warm_start(peer, spec);
  if (!spec.hostfile.empty()) check_hostfile(peer, spec.hostfile);
  return spec;
}

}  // namespace quadcrl::daemon
