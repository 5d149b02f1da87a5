#include "workers/mpi/host_state.hpp"

#include <span>
#include <stdexcept>

namespace quadcrl::workers {

namespace {

void moments_to_sums(double count, std::span<const double> mean, std::span<const double> m2, std::span<double> sums) {
  const std::size_t d = mean.size();
  sums[0] = count;
  for (std::size_t i = 0; i < d; ++i) {
    sums[1 + i] = count * mean[i];
    sums[1 + d + i] = m2[i] + count * mean[i] * mean[i];
  }
}

void sums_to_moments(std::span<const double> sums, double& count, std::span<double> mean, std::span<double> m2) {
  const std::size_t d = mean.size();
  count = sums[0];
  for (std::size_t i = 0; i < d; ++i) {
    mean[i] = count > 0 ? sums[1 + i] / count : 0.0;
    m2[i] = count > 0 ? sums[1 + d + i] - count * mean[i] * mean[i] : 0.0;
  }
}

template <class T>
void subtract(const std::vector<T>& a, const std::vector<T>& b, std::vector<T>& out) {
  for (std::size_t i = 0; i < out.size(); ++i) out[i] = a[i] - b[i];
}

}  // namespace

HostState empty_state(const shm::StoreLayout& l) {
  return {std::vector<float>(l.theta_count),
          std::vector<float>(l.phi_count),
          std::vector<double>(1 + 2 * static_cast<std::size_t>(l.statistics_size)),
          0,
          0,
          0};
}

void read_host_state(shm::ParameterStore& store, HostState& s) {
  s.version = store.version().load();  // first: a change counted is in θ (staleness errs high)
  store.read_theta(s.theta);
  store.read_phi(s.phi);
  store.with_statistics(
      [&](double& count, std::span<double> mean, std::span<double> m2) { moments_to_sums(count, mean, m2, s.sums); });
  s.steps = store.env_steps().load();
  s.updates = store.updates().load();
}

void difference(const HostState& a, const HostState& b, HostState& out) {
  subtract(a.theta, b.theta, out.theta);
  subtract(a.phi, b.phi, out.phi);
  subtract(a.sums, b.sums, out.sums);
  out.steps = a.steps - b.steps;
  out.updates = a.updates - b.updates;
  out.version = a.version - b.version;
}

void add_to_store(shm::ParameterStore& store, const HostState& delta, std::vector<double>& scratch) {
  if (scratch.size() != delta.sums.size()) throw std::invalid_argument("add_to_store: scratch is not of the sums' size");
  store.add_theta(delta.theta);
  store.add_phi(delta.phi);
  store.with_statistics([&](double& count, std::span<double> mean, std::span<double> m2) {
    moments_to_sums(count, mean, m2, scratch);
    for (std::size_t i = 0; i < scratch.size(); ++i) scratch[i] += delta.sums[i];
    sums_to_moments(scratch, count, mean, m2);
  });
  store.env_steps().fetch_add(delta.steps);
  store.updates().fetch_add(delta.updates);
  store.version().fetch_add(delta.version);
}

}  // namespace quadcrl::workers
