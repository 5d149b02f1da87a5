// soiamd's recall round trip through SoiamClient over its Unix socket (target: ≤ 100 µs at
// the median), with about 4,000 nodes in its largest network. Starts its own soiamd on a temporary
// socket; the counter median_us is the median of every round trip of a run.
//   build/release/test/bench/bench_soiamd --benchmark_repetitions=5 --benchmark_report_aggregates_only=true
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <random>
#include <thread>
#include <vector>

#include <benchmark/benchmark.h>

#include "daemon/soiamd/soiam_client.hpp"

namespace {

namespace fs = std::filesystem;
namespace soiam = quadcrl::policy::soiam;
using Clock = std::chrono::steady_clock;

const std::string kSoiamd = std::string(QUADCRL_BINARY_DIR) + "/bin/soiamd";

pid_t start_soiamd(const fs::path& dir) {
  fs::create_directories(dir);
  const std::string socket = (dir / "sock").string(), memory = (dir / "memory.soim").string();
  const pid_t pid = ::fork();
  if (pid == 0) {
    // λ beyond the fill: no sparse-node deletion while the memory grows.
    ::execl(kSoiamd.c_str(), kSoiamd.c_str(), "--socket", socket.c_str(), "--memory", memory.c_str(), "--save-every", "0",
            "--lambda", "10000000", "--log-level", "warning", nullptr);
    ::_exit(127);
  }
  for (int k = 0; k < 500 && !fs::exists(socket); ++k) std::this_thread::sleep_for(std::chrono::milliseconds(10));
  return pid;
}

// Learns flights of unrelated samples (spread positions and commands) until the largest
// network has `nodes` nodes; returns its size.
long long fill(quadcrl::daemon::SoiamClient& client, long long nodes) {
  std::mt19937_64 rng(1);
  std::uniform_real_distribution<float> position(-3.0f, 3.0f), command(-1.0f, 1.0f);
  std::vector<soiam::Sample> flight(1'000);
  long long size = 0;
  for (int round = 0; round < 1000 && size < nodes; ++round) {
    for (soiam::Sample& s : flight) s = {position(rng), position(rng), position(rng), command(rng), command(rng), command(rng)};
    client.learn(flight, soiam::Planes::kBoth);
    const nlohmann::json stats = client.request({{"cmd", "stats"}});
    for (const auto& [name, network] : stats["networks"].items()) size = std::max(size, network["nodes"].get<long long>());
  }
  return size;
}

void BM_SoiamdRecallRoundTrip(benchmark::State& state, const std::string& socket) {
  quadcrl::daemon::SoiamClient client(socket);
  std::mt19937_64 rng(2);
  std::uniform_real_distribution<float> position(-2.0f, 2.0f);
  std::vector<double> us;
  us.reserve(1 << 20);
  soiam::Window w;
  soiam::Recalled out;
  for (auto _ : state) {
    for (soiam::Sample& s : w) s = {position(rng), position(rng), position(rng)};
    const auto t0 = Clock::now();
    benchmark::DoNotOptimize(client.recall(w, out));
    us.push_back(std::chrono::duration<double, std::micro>(Clock::now() - t0).count());
  }
  std::nth_element(us.begin(), us.begin() + us.size() / 2, us.end());
  state.counters["median_us"] = us[us.size() / 2];
}

}  // namespace

int main(int argc, char** argv) {
  benchmark::Initialize(&argc, argv);
  const fs::path dir = fs::temp_directory_path() / ("bench_soiamd_" + std::to_string(::getpid()));
  const pid_t daemon = start_soiamd(dir);
  const std::string socket = (dir / "sock").string();
  {
    quadcrl::daemon::SoiamClient client(socket);
    std::printf("soiamd memory: %lld nodes in the largest network\n", fill(client, 4'000));
  }
  benchmark::RegisterBenchmark("BM_SoiamdRecallRoundTrip", BM_SoiamdRecallRoundTrip, socket)->Unit(benchmark::kMicrosecond);
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  ::kill(daemon, SIGTERM);
  ::waitpid(daemon, nullptr, 0);
  fs::remove_all(dir);
  return 0;
}
