#include "workers/mpi/mpi_world.hpp"

#include <mpi.h>

#include <cstdlib>
#include <stdexcept>
#include <vector>

namespace quadcrl::workers {

MpiSession::MpiSession() {
  if (!launched_by_mpirun()) return;
  int provided = 0;
  MPI_Init_thread(nullptr, nullptr, MPI_THREAD_SERIALIZED, &provided);
  initialised_ = true;
  if (provided < MPI_THREAD_SERIALIZED) {
    MPI_Finalize();
    throw std::runtime_error("MPI provides no MPI_THREAD_SERIALIZED: the proxy thread could not call it");
  }
  MPI_Comm_rank(MPI_COMM_WORLD, &world_.rank);
  MPI_Comm_size(MPI_COMM_WORLD, &world_.size);
}

MpiSession::~MpiSession() {
  if (initialised_) MPI_Finalize();
}

void MpiSession::abort(int code) const {
  if (initialised_) MPI_Abort(MPI_COMM_WORLD, code);
  std::exit(code);
}

void check_same_on_every_rank(const MpiWorld& world, const std::string& what, std::int64_t value) {
  if (!world.distributed()) return;
  std::vector<std::int64_t> values(world.size);
  MPI_Allgather(&value, 1, MPI_INT64_T, values.data(), 1, MPI_INT64_T, MPI_COMM_WORLD);
  for (int r = 0; r < world.size; ++r)
    if (values[r] != values[0])
      throw std::runtime_error("ranks disagree on " + what + ": rank 0 has " + std::to_string(values[0]) + ", rank " +
                               std::to_string(r) + " " + std::to_string(values[r]));
}

}  // namespace quadcrl::workers
