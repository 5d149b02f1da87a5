// One training job on several hosts: `mpirun -np H quadcrl train --mode sync|async
// --workers N …` runs the job on H ranks of N forked workers each.
//
// Shape. Open MPI does not allow MPI calls in a child forked after MPI_Init, and within a host
// the job forks its workers (workers/supervision/job_runner.hpp). So a rank's job runner is its host's
// only MPI process, and one thread of it, the proxy (workers/mpi/mpi_proxy.hpp), is the host's
// only MPI caller (MPI_THREAD_SERIALIZED: the main thread calls MPI only to start and end):
//   sync   the proxy is the last member of the host's sync group (shm/sync_group.hpp): it
//          takes the host's sum of every reduction, MPI_Allgathers the hosts' sums, adds them
//          in rank order (a fixed order, so every worker of every host gets the same bits,
//          whatever algorithm MPI_Allreduce would pick) and hands the result to the workers;
//   async  rank 0's store holds the job's θ, φ, statistics and counters; every other rank's
//          proxy sends it what its host's workers added since their last exchange and takes
//          back the job's state, by point-to-point messages from a communication thread.
//          Not one-sided MPI_Accumulate on a window at rank 0: rank 0's own workers add into
//          the shared-memory store with atomic_ref, which MPI's accumulates do not co-operate
//          with, and passive-target progress over TCP needs a progress thread anyway.
// Why a proxy thread and not one rank per worker (workers == 1 per rank, in-process): a host
// keeps its forked workers, their respawns and heartbeats, its shared-memory sums (one MPI
// exchange per host, not per worker) and its HOGWILD adds. Its cost per sum is one more
// member at the host's two barriers and one copy of the host's sum (the in-process variant
// was not built, so not measured against it). What the exchanges cost, measured with
// scripts/bench-scale: docs/scaling.md.
// Worker k of rank r is the job's worker r·N + k of H·N: its seed, its share of the batch
// and of the environments follow from that (workers/concurrent/worker_process.hpp), so ranks never
// replay one another's episodes and a checkpoint resumes on any H·N.
//
// Rank 0 owns the job's folder: metrics.csv (one row per update in sync; in async its own
// workers' rows and those the other ranks send it), eval.csv, the checkpoints and the
// progress output. The other ranks write nothing.
//
// Without mpirun nothing changes: MPI is not even initialised (no singleton MPI_Init, which
// would start an orted for a one-process world), and a world of one rank runs the job exactly
// as before, without a proxy. So quadcrld's job processes, the tests and `quadcrl train` pay
// nothing for it. quadcrld runs a job whose spec names hosts by starting
// `mpirun … quadcrl train --spec FILE` from its job process (daemon/quadcrld/job_process.hpp).
#pragma once

#include <cstdint>
#include <cstdlib>
#include <string>

namespace quadcrl::workers {

struct MpiWorld {
  int rank = 0;
  int size = 1;
  bool distributed() const { return size > 1; }
};

// True when mpirun started this process (Open MPI's or PMIx's rank variables are set).
inline bool launched_by_mpirun() { return std::getenv("OMPI_COMM_WORLD_SIZE") || std::getenv("PMIX_RANK"); }

// MPI for the lifetime of the object when mpirun started the process; a world of one
// otherwise. Throws std::runtime_error when mpirun started it but quadcrl was built without
// MPI (QUADCRL_MPI=OFF). One per process.
class MpiSession {
 public:
  MpiSession();
  ~MpiSession();
  MpiSession(const MpiSession&) = delete;
  MpiSession& operator=(const MpiSession&) = delete;

  const MpiWorld& world() const { return world_; }
  // Ends every rank of the job with `code` (MPI_Abort): a rank that failed must not leave
  // the others waiting for it in a collective.
  [[noreturn]] void abort(int code) const;

 private:
  MpiWorld world_;
  bool initialised_ = false;
};

// Throws std::runtime_error naming `what` unless every rank of `world` passes the same value
// (the ranks of one job must agree on their worker count and their starting θ).
void check_same_on_every_rank(const MpiWorld& world, const std::string& what, std::int64_t value);

}  // namespace quadcrl::workers
