// The async exchange's message between a rank and rank 0 (workers/mpi/mpi_proxy.hpp), as
// bytes: a flag (the sender stops; in an answer: the receiver must), a state (a change on
// the way to rank 0, the job's state on the way back) and metrics records. Not thread-safe;
// its buffer is reused from message to message.
#pragma once

#include <cstdint>
#include <cstring>
#include <stdexcept>
#include <vector>

#include "shm/parameter_store.hpp"
#include "workers/mpi/host_state.hpp"

namespace quadcrl::workers {

inline constexpr int kMaxRecordsPerMessage = 256;

class Message {
 public:
  void pack(std::int64_t flag, const HostState& s, const std::vector<shm::MetricsRecord>& records) {
    bytes_.clear();
    put(&flag, 1);
    put(&s.steps, 1), put(&s.updates, 1), put(&s.version, 1);
    put(s.theta.data(), s.theta.size()), put(s.phi.data(), s.phi.size()), put(s.sums.data(), s.sums.size());
    put(records.data(), records.size());
  }
  // Returns the flag; throws std::runtime_error for a message shorter than `s` needs.
  std::int64_t unpack(HostState& s, std::vector<shm::MetricsRecord>& records) {
    std::size_t at = 0;
    std::int64_t flag = 0;
    take(at, &flag, 1);
    take(at, &s.steps, 1), take(at, &s.updates, 1), take(at, &s.version, 1);
    take(at, s.theta.data(), s.theta.size()), take(at, s.phi.data(), s.phi.size()), take(at, s.sums.data(), s.sums.size());
    records.resize((bytes_.size() - at) / sizeof(shm::MetricsRecord));
    take(at, records.data(), records.size());
    return flag;
  }
  std::vector<char>& bytes() { return bytes_; }

 private:
  template <class T>
  void put(const T* values, std::size_t n) {
    const std::size_t at = bytes_.size();
    bytes_.resize(at + n * sizeof(T));
    if (n > 0) std::memcpy(bytes_.data() + at, values, n * sizeof(T));
  }
  template <class T>
  void take(std::size_t& at, T* values, std::size_t n) {
    if (at + n * sizeof(T) > bytes_.size()) throw std::runtime_error("a truncated message from another rank");
    std::memcpy(values, bytes_.data() + at, n * sizeof(T));
    at += n * sizeof(T);
  }
  std::vector<char> bytes_;
};

}  // namespace quadcrl::workers
