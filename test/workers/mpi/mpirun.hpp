// Running the test's own program or quadcrl under mpirun, as the MPI tests do: every rank on
// this machine over TCP on loopback (so the network path is exercised), bounded in time.
#pragma once

#include <sys/wait.h>
#include <unistd.h>

#include <filesystem>
#include <set>
#include <string>
#include <vector>

#include "test/daemon/process_helpers.hpp"

namespace quadcrl::test {

// `mpirun` with this machine's options: more ranks than cores, TCP, and as root if we are.
inline std::vector<std::string> mpirun_command() {
  std::vector<std::string> c = {QUADCRL_MPIEXEC, "--oversubscribe", "--mca", "btl", "self,tcp"};
  if (::geteuid() == 0) c.push_back("--allow-run-as-root");
  return c;
}

// fresh_dir(name), made.
inline std::filesystem::path made_dir(const std::string& name) {
  const std::filesystem::path dir = fresh_dir(name);
  std::filesystem::create_directories(dir);
  return dir;
}

struct MpirunOutcome {
  bool ended = false;  // within the time given
  int exit_code = -1;  // mpirun's
  std::string log;     // its stdout and stderr
};

// Runs mpirun_command() + `args` with stdout and stderr into `log`; ends it after `timeout_s`.
inline MpirunOutcome run_mpirun(const std::vector<std::string>& args, const std::filesystem::path& log, double timeout_s) {
  std::vector<std::string> command = mpirun_command();
  command.insert(command.end(), args.begin(), args.end());
  const pid_t pid = ::fork();
  if (pid == 0) {
    std::freopen(log.c_str(), "w", stdout);
    ::dup2(::fileno(stdout), STDERR_FILENO);
    std::vector<char*> argv;
    for (std::string& a : command) argv.push_back(a.data());
    argv.push_back(nullptr);
    ::execv(argv[0], argv.data());
    ::_exit(127);
  }
  MpirunOutcome outcome;
  outcome.ended = exits_within(pid, timeout_s);
  if (!outcome.ended) {  // mpirun ends its ranks on SIGTERM
    ::kill(pid, SIGTERM);
    if (!exits_within(pid, 5.0)) ::kill(pid, SIGKILL);
  }
  int status = 0;
  ::waitpid(pid, &status, 0);
  outcome.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
  outcome.log = file_text(log);
  return outcome;
}

// The `quadcrl train` segments in /dev/shm ("quadcrl.train-<pid>", workers/supervision/job_runner.hpp).
inline std::set<std::string> train_segments() {
  std::set<std::string> names;
  for (const auto& entry : std::filesystem::directory_iterator("/dev/shm"))
    if (entry.path().filename().string().starts_with("quadcrl.train-")) names.insert(entry.path().string());
  return names;
}

// Removes the segments a killed job left (a SIGKILL-ed rank cannot): those that appeared since
// `before`, once their creator is gone (a rank mpirun killed may take a moment to die).
inline void remove_segments_left_since(const std::set<std::string>& before) {
  for (const std::string& name : train_segments()) {
    const pid_t creator = std::stoi(name.substr(name.rfind('-') + 1));
    if (!before.contains(name) && exits_within(creator, 10.0)) std::filesystem::remove(name);
  }
}

}  // namespace quadcrl::test
