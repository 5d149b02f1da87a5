// workers/mpi/mpi_world.hpp and workers/mpi/mpi_proxy.hpp in a build without MPI (QUADCRL_MPI=OFF):
// every world is of one rank, and a process that mpirun started says it cannot join.
#include <cstdlib>
#include <stdexcept>

#include "workers/mpi/host_state.hpp"
#include "workers/mpi/mpi_proxy.hpp"
#include "workers/mpi/mpi_world.hpp"

namespace quadcrl::workers {

MpiSession::MpiSession() {
  if (launched_by_mpirun())
    throw std::runtime_error("started by mpirun, but this quadcrl was built without MPI (cmake -DQUADCRL_MPI=ON)");
}

MpiSession::~MpiSession() = default;

void MpiSession::abort(int code) const { std::exit(code); }

void check_same_on_every_rank(const MpiWorld&, const std::string&, std::int64_t) {}

MpiProxy::MpiProxy(const std::string&, const shm::StoreLayout&, const MpiWorld& world, const MpiProxyConfig& config)
    : world_(world), config_(config) {
  throw std::logic_error("an MPI proxy in a build without MPI");
}

MpiProxy::~MpiProxy() = default;
void MpiProxy::finish() {}
std::string MpiProxy::error() const { return {}; }
ProxyTraffic MpiProxy::traffic() const { return traffic_; }
std::string ProxyTraffic::summary() const { return {}; }

}  // namespace quadcrl::workers
