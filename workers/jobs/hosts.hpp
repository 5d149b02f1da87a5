// A job on several hosts (how its ranks train: workers/mpi/mpi_world.hpp). Its spec names
// them (`hosts`, or a `hostfile`); `quadcrl train --hosts …` and quadcrld's job process then run
// `mpirun … quadcrl train --spec FILE` with one rank on each, every rank reading the spec the
// job wrote for them (without the hosts) and rank 0 writing the job's folder and its result.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "workers/jobs/job_spec.hpp"

namespace quadcrl::workers {

inline constexpr std::size_t kMaxHostfileBytes = 1 << 20;

// The host names of a hostfile `file` holding `text`: each line's first word ('#' starts a
// comment; the rest of a line, Open MPI's `slots=…` say, is ignored: a job runs one rank per
// line, with the job's `workers`). Throws FieldError("hostfile", …) for a bad name, a name
// with ":WORKERS", none or too many.
std::vector<std::string> parse_hostfile(const std::string& text, const std::filesystem::path& file);
// Also for a file it cannot read or one larger than kMaxHostfileBytes.
std::vector<std::string> read_hostfile(const std::filesystem::path& file);

// The job's hosts as mpirun takes them: one name per rank, the workers dropped (mpirun's
// "a:2" means two slots on a, not two workers). Reads the hostfile if the spec names one.
std::vector<std::string> rank_hosts(const JobSpec& spec);

// What every rank runs: the spec without its hosts.
JobSpec rank_spec(JobSpec spec);

struct MpirunLauncher {
  std::string mpirun = "mpirun";     // the program (a path, or a name looked up in PATH)
  std::vector<std::string> options;  // before the job's own: --mca …, --oversubscribe, a hostfile's ssh agent
  std::string program;               // quadcrl, at the same path on every host
};

// mpirun [options] -np H --host a,b,… PROGRAM train --spec SPEC --out OUT [--result RESULT]
std::vector<std::string> mpirun_command(const MpirunLauncher& launcher, const std::vector<std::string>& hosts,
                                        const std::filesystem::path& spec_file, const std::filesystem::path& out,
                                        const std::filesystem::path& result);

// The end of a rank-0 run, as `train --result FILE` writes it (atomically) for the job process
// that started mpirun: whether it stopped on request or spent its budget, and its counters.
void write_run_result(const std::filesystem::path& file, const RunResult& result);
RunResult read_run_result(const std::filesystem::path& file);  // throws std::runtime_error

// Replaces this process with `command` (looked up in PATH); returns only if that failed, with
// errno saying why.
void exec_command(std::vector<std::string> command);

// Splits a configured option string on spaces (no quoting: mpirun's options need none).
std::vector<std::string> split_options(const std::string& text);

}  // namespace quadcrl::workers
