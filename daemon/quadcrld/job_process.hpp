// The process that runs one job for quadcrld: forked by the daemon, it writes everything into
// the job's folder (checkpoint.qcrl, metrics.csv, eval.csv, best.qcrl, log) and forks the
// job's workers itself, so the daemon's event loop never blocks on training. It dies with
// the daemon (PR_SET_PDEATHSIG: SIGTERM, then a final checkpoint), resumes from the folder's
// checkpoint when there is one, and answers SIGTERM (stop, with a checkpoint — within the
// spec's stop_timeout, or the process ends itself, kRunnerOverdue) and SIGUSR1 (checkpoint
// now). It leads a process group with its workers. It runs as the job's owner
// (docs/service.md, "Security").
//
// A job on several hosts (its spec names `hosts` or a `hostfile`; workers/jobs/hosts.hpp) is
// run by mpirun instead: the job process writes the ranks' spec (mpi-spec.json, resuming from
// the folder's checkpoint), runs `mpirun … quadcrl train --spec mpi-spec.json --out DIR
// --result result.json` as its child and supervises it — a stop becomes SIGUSR2 and a
// checkpoint request SIGUSR1, which mpirun forwards to every rank; rank 0 writes the folder —
// and reports how it ended as a local job does: finished or stopped by result.json, a rank that
// failed by the error its log shows, a rank that was killed as a crash (kRunnerRankDied).
#pragma once

#include <filesystem>
#include <string>

#include "daemon/common/credentials.hpp"
#include "workers/jobs/hosts.hpp"
#include "workers/jobs/training_job.hpp"

namespace quadcrl::daemon {

inline constexpr int kRunnerFinished = 0;  // the budget is spent
inline constexpr int kRunnerFailed = 1;    // the reason is on the report pipe and in DIR/log
inline constexpr int kRunnerStopped = 3;   // stopped on request after a final checkpoint
inline constexpr int kRunnerRankDied = 4;  // a rank of a job on several hosts was killed (restarts as a crash)
inline constexpr int kRunnerOverdue = 5;   // did not stop within the spec's stop_timeout of being told (reason reported)

// The daemon's end of a pipe the job process reports its failure on — not through the job
// folder, whose disk may be the thing that failed.
inline constexpr int kReportFd = 3;

// Called in the child right after fork(), with the report pipe's write end on kReportFd;
// never returns. `daemon` is the pid of the process that forked it (taken before the fork:
// if the daemon dies right after it, the child's getppid() already names another). `run_id` names the job's shared-memory segment
// for this start. A daemon running as root has handed `dir` over to `owner` (Server::start_job): the process drops to `owner` —
// before it opens anything the spec names or loads a plugin — and works in `dir` as its working directory. `mpirun` runs the jobs
// that name hosts.
[[noreturn]] void run_job_process(pid_t daemon, const workers::JobSpec& spec, const std::filesystem::path& dir,
                                  const std::string& run_id, const Credentials& owner, const workers::MpirunLauncher& mpirun);

}  // namespace quadcrl::daemon
