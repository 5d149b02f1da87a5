#include "workers/mpi_proxy.hpp"

#include <mpi.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <memory>
#include <stdexcept>
#include <vector>

#include "faults/crash_point.hpp"
#include "shm/sync_group.hpp"

namespace quadcrl::workers {

namespace {

using Clock = std::chrono::steady_clock;

double seconds_since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

}  // namespace

// What a proxy's loops share: the rank, the job, the counts, and the flag that abandons
// every wait (the runner failed; MPI_Abort follows).
struct ProxyContext {
  const MpiWorld world;
  const MpiProxyConfig config;
  ProxyTraffic& traffic;
  const std::atomic<bool>& abandoned;

  // Waits until `ready()` (an MPI_Test) without spinning a core the workers need.
  template <class Ready>
  void wait(const char* what, Ready ready) const {
    const Clock::time_point start = Clock::now();
    while (!ready()) {
      if (abandoned.load()) throw std::runtime_error("abandoned while waiting for " + std::string(what));
      if (seconds_since(start) > config.peer_timeout_s)
        throw std::runtime_error("waited " + std::to_string(static_cast<int>(config.peer_timeout_s)) + " s for " + what);
      std::this_thread::sleep_for(std::chrono::microseconds(50));
    }
  }
  void wait(const char* what, MPI_Request& request, MPI_Status* status = MPI_STATUS_IGNORE) const {
    wait(what, [&] {
      int done = 0;
      MPI_Test(&request, &done, status);
      return done != 0;
    });
  }
};

// ---- async: the host's state as an exchange sees it, and differences of it ----

// θ, φ, the normaliser as sums (count, Σx, Σx², additive unlike mean and m2) and counters.
struct HostState {
  std::vector<float> theta, phi;
  std::vector<double> sums;
  std::int64_t steps = 0, updates = 0, version = 0;
};

namespace {

HostState empty_state(const shm::StoreLayout& l) {
  return {std::vector<float>(l.theta_count), std::vector<float>(l.phi_count),
          std::vector<double>(1 + 2 * static_cast<std::size_t>(l.statistics_size)), 0, 0, 0};
}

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

void read_host_state(shm::ParameterStore& store, HostState& s) {
  s.version = store.version().load();  // first: a change counted is in θ (staleness errs high)
  store.read_theta(s.theta);
  store.read_phi(s.phi);
  store.with_statistics([&](double& count, std::span<double> mean, std::span<double> m2) { moments_to_sums(count, mean, m2, s.sums); });
  s.steps = store.env_steps().load();
  s.updates = store.updates().load();
}

template <class T>
void subtract(const std::vector<T>& a, const std::vector<T>& b, std::vector<T>& out) {
  for (std::size_t i = 0; i < out.size(); ++i) out[i] = a[i] - b[i];
}

// out = a − b, field by field.
void difference(const HostState& a, const HostState& b, HostState& out) {
  subtract(a.theta, b.theta, out.theta);
  subtract(a.phi, b.phi, out.phi);
  subtract(a.sums, b.sums, out.sums);
  out.steps = a.steps - b.steps;
  out.updates = a.updates - b.updates;
  out.version = a.version - b.version;
}

// Adds `delta` into the store (the statistics under their lock, so no merge is lost).
void add_to_store(shm::ParameterStore& store, const HostState& delta) {
  store.add_theta(delta.theta);
  store.add_phi(delta.phi);
  store.with_statistics([&](double& count, std::span<double> mean, std::span<double> m2) {
    std::vector<double> sums(delta.sums.size());
    moments_to_sums(count, mean, m2, sums);
    for (std::size_t i = 0; i < sums.size(); ++i) sums[i] += delta.sums[i];
    sums_to_moments(sums, count, mean, m2);
  });
  store.env_steps().fetch_add(delta.steps);
  store.updates().fetch_add(delta.updates);
  store.version().fetch_add(delta.version);
}

// A message: a flag (the sender stops; in an answer: the receiver must), a state (a change
// on the way to rank 0, the job's state on the way back) and metrics records.
constexpr int kTag = 17;
constexpr int kMaxRecordsPerMessage = 256;

class Message {
 public:
  void pack(std::int64_t flag, const HostState& s, const std::vector<shm::MetricsRecord>& records) {
    bytes_.clear();
    put(&flag, 1);
    put(&s.steps, 1), put(&s.updates, 1), put(&s.version, 1);
    put(s.theta.data(), s.theta.size()), put(s.phi.data(), s.phi.size()), put(s.sums.data(), s.sums.size());
    put(records.data(), records.size());
  }
  // Returns the flag.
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

// The other ranks' side: exchanges until rank 0 answers with the stop.
class AsyncClient {
 public:
  // `start`: the job's state the runner wrote, which rank 0 starts from too.
  AsyncClient(shm::ParameterStore& store, const ProxyContext& context, HostState start)
      : store_(store), context_(context), base_(std::move(start)), now_(base_), delta_(base_) {}

  void run() {
    for (bool stop = false; !stop;) {
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
      stop = exchange();
    }
  }

 private:
  bool exchange() {
    read_host_state(store_, now_);
    difference(now_, base_, delta_);
    collect_records();
    message_.pack(store_.stop_requested() ? 1 : 0, delta_, records_);
    faults::crash_point(faults::CrashPoint::kMpiExchange);
    const Clock::time_point start = Clock::now();
    send(message_.bytes());
    receive_answer();
    context_.traffic.seconds += seconds_since(start);
    context_.traffic.exchanges += 1;
    const bool stop = message_.unpack(base_, records_) != 0;  // base_: the job's state now
    difference(base_, now_, delta_);
    add_to_store(store_, delta_);
    if (stop) store_.request_stop();
    return stop;
  }

  // This host's records, renumbered to the job's workers.
  void collect_records() {
    records_.clear();
    shm::MetricsRecord r;
    std::int64_t dropped = 0;
    while (static_cast<int>(records_.size()) < kMaxRecordsPerMessage && store_.drain_one(r, dropped)) {
      r.worker += context_.world.rank * context_.config.workers;
      records_.push_back(r);
    }
  }

  void send(std::vector<char>& bytes) {
    MPI_Request request;
    MPI_Isend(bytes.data(), static_cast<int>(bytes.size()), MPI_BYTE, 0, kTag, MPI_COMM_WORLD, &request);
    context_.wait("rank 0 to take a change", request);
    context_.traffic.bytes += static_cast<std::int64_t>(bytes.size());
  }

  void receive_answer() {
    std::vector<char>& bytes = message_.bytes();
    bytes.resize(bytes.size() + kMaxRecordsPerMessage * sizeof(shm::MetricsRecord));  // an answer has no records
    MPI_Request request;
    MPI_Irecv(bytes.data(), static_cast<int>(bytes.size()), MPI_BYTE, 0, kTag, MPI_COMM_WORLD, &request);
    MPI_Status status;
    context_.wait("rank 0's answer", request, &status);
    int count = 0;
    MPI_Get_count(&status, MPI_BYTE, &count);
    bytes.resize(count);
    context_.traffic.bytes += count;
  }

  shm::ParameterStore& store_;
  const ProxyContext& context_;
  HostState base_, now_, delta_;  // base_: the job's state after the last exchange
  std::vector<shm::MetricsRecord> records_;
  Message message_;
};

// Rank 0's side: applies each rank's change to its store (the job's) and answers with the
// store's state, until every other rank was told to stop.
class AsyncServer {
 public:
  AsyncServer(shm::ParameterStore& store, const ProxyContext& context)
      : store_(store), context_(context), state_(empty_state(store.layout())) {}

  void run() {
    for (int running = context_.world.size - 1; running > 0;) running -= serve_one() ? 1 : 0;
  }

 private:
  // Returns whether the rank it served was told to stop.
  bool serve_one() {
    const int source = receive();
    const Clock::time_point start = Clock::now();
    const bool stopping = message_.unpack(state_, records_) != 0;
    add_to_store(store_, state_);
    for (const shm::MetricsRecord& r : records_) store_.publish(r);
    const bool stop = stopping || store_.stop_requested() || store_.env_steps().load() >= context_.config.max_steps;
    read_host_state(store_, state_);
    records_.clear();
    message_.pack(stop ? 1 : 0, state_, records_);
    MPI_Request request;
    MPI_Isend(message_.bytes().data(), static_cast<int>(message_.bytes().size()), MPI_BYTE, source, kTag, MPI_COMM_WORLD, &request);
    context_.wait("a rank to take its answer", request);
    context_.traffic.bytes += static_cast<std::int64_t>(message_.bytes().size());
    context_.traffic.seconds += seconds_since(start);
    context_.traffic.exchanges += 1;
    return stop;
  }

  // Waits for the next message from any rank; returns its sender.
  int receive() {
    MPI_Status status;
    context_.wait("the other ranks' changes", [&] {
      int arrived = 0;
      MPI_Iprobe(MPI_ANY_SOURCE, kTag, MPI_COMM_WORLD, &arrived, &status);
      return arrived != 0;
    });
    int count = 0;
    MPI_Get_count(&status, MPI_BYTE, &count);
    message_.bytes().resize(count);
    MPI_Recv(message_.bytes().data(), count, MPI_BYTE, status.MPI_SOURCE, kTag, MPI_COMM_WORLD, MPI_STATUS_IGNORE);
    context_.traffic.bytes += count;
    return status.MPI_SOURCE;
  }

  shm::ParameterStore& store_;
  const ProxyContext& context_;
  HostState state_;
  std::vector<shm::MetricsRecord> records_;
  Message message_;
};

// Sync's split of each update's time between the proxy's exchanges (ProxyTraffic).
class UpdateClock {
 public:
  UpdateClock(shm::ParameterStore& store, ProxyTraffic& traffic)
      : store_(store), traffic_(traffic), updates_(store.updates().load()), last_(Clock::now()) {}

  void exchange_starts() {
    const double gap = seconds_since(last_);
    if (const std::int64_t updates = store_.updates().load(); updates != updates_) {  // the leader counted one
      updates_ = updates;
      traffic_.updates += 1;
      traffic_.rollout_s += longest_gap_;
      traffic_.compute_s += gaps_ - longest_gap_;
      gaps_ = longest_gap_ = 0.0;
    }
    gaps_ += gap;
    longest_gap_ = std::max(longest_gap_, gap);
  }
  void exchange_ends() { last_ = Clock::now(); }

 private:
  shm::ParameterStore& store_;
  ProxyTraffic& traffic_;
  std::int64_t updates_;
  Clock::time_point last_;
  double gaps_ = 0.0, longest_gap_ = 0.0;
};

}  // namespace

std::string ProxyTraffic::summary() const {
  char text[256];
  if (updates > 0) {
    const double n = static_cast<double>(updates);
    std::snprintf(text, sizeof text,
                  "%lld updates; per update: %.1f sums, %.0f bytes, rollout %.4f s, compute %.4f s, reduce %.4f s",
                  static_cast<long long>(updates), exchanges / n, bytes / n, rollout_s / n, compute_s / n, seconds / n);
  } else {
    const double n = std::max<double>(exchanges, 1);
    std::snprintf(text, sizeof text, "%lld exchanges; per exchange: %.0f bytes, %.4f s", static_cast<long long>(exchanges),
                  bytes / n, seconds / n);
  }
  return text;
}

namespace {

// What an async client's first exchange counts from, read in the runner's thread before the
// proxy's starts: read there, a change a worker made first would never reach rank 0.
std::unique_ptr<HostState> starting_state(const std::string& job_id, const shm::StoreLayout& layout, const MpiWorld& world,
                                          const MpiProxyConfig& config) {
  if (config.sync || world.rank == 0) return nullptr;
  shm::ParameterStore store = shm::ParameterStore::attach(job_id, layout);
  auto state = std::make_unique<HostState>(empty_state(layout));
  read_host_state(store, *state);
  return state;
}

}  // namespace

MpiProxy::MpiProxy(const std::string& job_id, const shm::StoreLayout& layout, const MpiWorld& world,
                   const MpiProxyConfig& config)
    : world_(world),
      config_(config),
      start_(starting_state(job_id, layout, world, config)),
      thread_([this, job_id, layout] { run(job_id, layout); }) {}

MpiProxy::~MpiProxy() {
  abandoned_.store(true);
  finish();
}

void MpiProxy::finish() {
  cancelled_.store(true);
  if (thread_.joinable()) thread_.join();
}

std::string MpiProxy::error() const {
  const std::lock_guard lock(error_mutex_);
  return error_;
}

ProxyTraffic MpiProxy::traffic() const { return traffic_; }

void MpiProxy::fail(const std::string& why) {
  const std::lock_guard lock(error_mutex_);
  error_ = "rank " + std::to_string(world_.rank) + "'s MPI proxy: " + why;
}

void MpiProxy::run(const std::string& job_id, const shm::StoreLayout& layout) {
  try {
    shm::ParameterStore store = shm::ParameterStore::attach(job_id, layout);
    const ProxyContext context{world_, config_, traffic_, abandoned_};
    if (config_.sync)
      serve_sync_group(store, context);
    else if (world_.rank == 0)
      AsyncServer(store, context).run();
    else
      AsyncClient(store, context, std::move(*start_)).run();
  } catch (const std::exception& e) {
    fail(e.what());
  }
}

void MpiProxy::serve_sync_group(shm::ParameterStore& store, const ProxyContext& context) {
  shm::SyncGroup group(store, store.layout().worker_count - 1, &cancelled_);
  std::vector<double> gathered;
  UpdateClock clock(store, traffic_);
  const auto across_ranks = [&](std::span<double> host_sum) {
    const std::size_t n = host_sum.size();
    gathered.resize(n * world_.size);
    faults::crash_point(faults::CrashPoint::kMpiExchange);
    clock.exchange_starts();
    const Clock::time_point start = Clock::now();
    MPI_Request request;
    MPI_Iallgather(host_sum.data(), static_cast<int>(n), MPI_DOUBLE, gathered.data(), static_cast<int>(n), MPI_DOUBLE,
                   MPI_COMM_WORLD, &request);
    context.wait("the other ranks' sums", request);
    for (std::size_t k = 0; k < n; ++k) {
      double sum = 0.0;
      for (int r = 0; r < world_.size; ++r) sum += gathered[r * n + k];  // rank order: the same bits everywhere
      host_sum[k] = sum;
    }
    traffic_.seconds += seconds_since(start);
    traffic_.bytes += static_cast<std::int64_t>(n * sizeof(double) * world_.size);
    traffic_.exchanges += 1;
    clock.exchange_ends();
  };
  try {
    group.rejoin();
    for (;;) group.serve_as_proxy(across_ranks);
  } catch (const shm::SyncCancelled&) {
    // The host's workers have exited.
  } catch (const shm::SyncAborted&) {
    throw std::runtime_error("a worker of this host died, and a sync round cannot restart on one host alone; "
                             "resume the job from its checkpoint");
  }
}

}  // namespace quadcrl::workers
