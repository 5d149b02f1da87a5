#include "workers/mpi/async_exchange.hpp"

#include <mpi.h>

#include <chrono>
#include <thread>
#include <vector>

#include "core/clock.hpp"
#include "faults/crash_point.hpp"
#include "workers/mpi/message.hpp"
#include "workers/mpi/proxy_context.hpp"

namespace quadcrl::workers {

namespace {

constexpr int kTag = 17;

// The other ranks' side: exchanges until rank 0 answers with the stop.
class AsyncClient {
 public:
  // `start`: the job's state the runner wrote, which rank 0 starts from too.
  AsyncClient(shm::ParameterStore& store, const ProxyContext& context, HostState start)
      : store_(store), context_(context), base_(std::move(start)), now_(base_), delta_(base_), scratch_(base_.sums.size()) {}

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
    const SteadyClock::time_point start = SteadyClock::now();
    send(message_.bytes());
    receive_answer();
    context_.traffic.seconds += seconds_since(start);
    context_.traffic.exchanges += 1;
    const bool stop = message_.unpack(base_, records_) != 0;  // base_: the job's state now
    difference(base_, now_, delta_);
    add_to_store(store_, delta_, scratch_);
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
  std::vector<double> scratch_;   // add_to_store's, under the statistics' lock
  std::vector<shm::MetricsRecord> records_;
  Message message_;
};

// Rank 0's side: applies each rank's change to its store (the job's) and answers with the
// store's state, until every other rank was told to stop.
class AsyncServer {
 public:
  AsyncServer(shm::ParameterStore& store, const ProxyContext& context)
      : store_(store), context_(context), state_(empty_state(store.layout())), scratch_(state_.sums.size()) {}

  void run() {
    for (int running = context_.world.size - 1; running > 0;) running -= serve_one() ? 1 : 0;
  }

 private:
  // Returns whether the rank it served was told to stop.
  bool serve_one() {
    const int source = receive();
    const SteadyClock::time_point start = SteadyClock::now();
    const bool stopping = message_.unpack(state_, records_) != 0;
    add_to_store(store_, state_, scratch_);
    for (const shm::MetricsRecord& r : records_) store_.publish(r);
    const bool stop = stopping || store_.stop_requested() || store_.env_steps().load() >= context_.config.max_steps;
    read_host_state(store_, state_);
    records_.clear();
    message_.pack(stop ? 1 : 0, state_, records_);
    MPI_Request request;
    MPI_Isend(message_.bytes().data(), static_cast<int>(message_.bytes().size()), MPI_BYTE, source, kTag, MPI_COMM_WORLD,
              &request);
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
  std::vector<double> scratch_;  // add_to_store's, under the statistics' lock
  std::vector<shm::MetricsRecord> records_;
  Message message_;
};

}  // namespace

void serve_async_ranks(shm::ParameterStore& store, const ProxyContext& context) { AsyncServer(store, context).run(); }

void exchange_with_rank_0(shm::ParameterStore& store, const ProxyContext& context, HostState start) {
  AsyncClient(store, context, std::move(start)).run();
}

}  // namespace quadcrl::workers
