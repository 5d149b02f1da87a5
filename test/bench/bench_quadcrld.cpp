// quadcrld's job table under load (targets: median submit ≤ 5 ms, `list` ≤ 5 ms after 1,000
// submits; a daemon restarted with stuck jobs answers `list` within 1 s). Starts its own
// quadcrld on a temporary state directory: two jobs stuck in user code (a plugin whose step()
// never returns) run and hold both job slots, so the 1,000 cartpole jobs submitted after them
// stay queued and the cores stay quiet. Then it kills the daemon with -9 and times a new one
// on the same state directory from its start to its first answer to `list`, its stuck jobs'
// processes still alive.
//   build/release/test/bench/bench_quadcrld [--submits N]
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <thread>
#include <vector>

#include <nlohmann/json.hpp>

#include "daemon/common/daemon_connection.hpp"

namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;
using quadcrl::daemon::DaemonConnection;

const std::string kQuadcrld = std::string(QUADCRL_BINARY_DIR) + "/bin/quadcrld";
const std::string kHangs = std::string(QUADCRL_BINARY_DIR) + "/test/libquadcrl_test_plugin_hangs.so";

pid_t start_quadcrld(const fs::path& dir) {
  const std::string socket = (dir / "sock").string(), state = (dir / "state").string();
  const pid_t pid = ::fork();
  if (pid == 0) {
    ::execl(kQuadcrld.c_str(), kQuadcrld.c_str(), "--socket", socket.c_str(), "--state-dir", state.c_str(), "--max-jobs", "2",
            "--max-workers", "2", "--log-level", "warning", nullptr);
    ::_exit(127);
  }
  return pid;
}

double ms_since(Clock::time_point t0) { return std::chrono::duration<double, std::milli>(Clock::now() - t0).count(); }

double median(std::vector<double> v) {
  std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
  return v[v.size() / 2];
}

// Connects as soon as the socket answers; returns the time from `t0` to the first `list` answered.
double first_list_ms(const fs::path& socket, Clock::time_point t0) {
  for (;;) {
    try {
      DaemonConnection c(socket.string());
      c.request({{"cmd", "list"}});
      return ms_since(t0);
    } catch (const std::exception&) {
      if (ms_since(t0) > 600'000) throw;
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
    }
  }
}

double list_ms(DaemonConnection& c, std::size_t* jobs) {
  const auto t0 = Clock::now();
  const nlohmann::json r = c.request({{"cmd", "list"}});
  const double ms = ms_since(t0);
  *jobs = r["jobs"].size();
  return ms;
}

double median_list_ms(DaemonConnection& c, std::size_t* jobs) {
  std::vector<double> ms;
  for (int k = 0; k < 21; ++k) ms.push_back(list_ms(c, jobs));
  return median(ms);
}

}  // namespace

int main(int argc, char** argv) {
  int submits = 1000;
  if (argc == 3 && std::string(argv[1]) == "--submits") submits = std::atoi(argv[2]);
  if (submits < 10) {
    std::fprintf(stderr, "usage: %s [--submits N≥10]\n", argv[0]);
    return 2;
  }
  const fs::path dir = fs::temp_directory_path() / ("bench-quadcrld-" + std::to_string(::getpid()));
  fs::create_directories(dir);
  pid_t daemon = start_quadcrld(dir);
  first_list_ms(dir / "sock", Clock::now());
  DaemonConnection c((dir / "sock").string());
  const nlohmann::json stuck{{"task", "plugin:" + kHangs}, {"mode", "serial"}, {"max_steps", 1'000'000}, {"stop_timeout", 5}};
  for (int k = 0; k < 2; ++k) c.request({{"cmd", "submit"}, {"spec", stuck}});
  const nlohmann::json queued{{"task", "cartpole"}, {"mode", "serial"}, {"policy", "mlp"}, {"max_steps", 100'000}};
  std::vector<double> submit_ms;
  for (int k = 0; k < submits; ++k) {
    const auto t0 = Clock::now();
    c.request({{"cmd", "submit"}, {"spec", queued}});
    submit_ms.push_back(ms_since(t0));
  }
  std::size_t jobs = 0;
  const double list_end = median_list_ms(c, &jobs);
  const std::vector<double> first(submit_ms.begin(), submit_ms.begin() + submits / 10),
      last(submit_ms.end() - submits / 10, submit_ms.end());
  std::printf("%d submits: median %.2f ms (first tenth %.2f, last tenth %.2f, max %.2f); list of %zu jobs: median %.2f ms\n",
              submits, median(submit_ms), median(first), median(last), *std::max_element(submit_ms.begin(), submit_ms.end()),
              jobs, list_end);

  ::kill(daemon, SIGKILL);
  ::waitpid(daemon, nullptr, 0);
  const auto restart = Clock::now();
  daemon = start_quadcrld(dir);
  const double restart_list = first_list_ms(dir / "sock", restart);
  DaemonConnection after((dir / "sock").string());
  const double list_after = median_list_ms(after, &jobs);
  std::printf("restarted with 2 stuck jobs: first list answered %.1f ms after its start; list of %zu jobs: median %.2f ms\n",
              restart_list, jobs, list_after);

  after.request({{"cmd", "shutdown"}});
  ::waitpid(daemon, nullptr, 0);
  fs::remove_all(dir);
  return 0;
}
