#include "daemon/client/dashboard/dashboard_command.hpp"

#include <pthread.h>
#include <signal.h>
#include <unistd.h>

#include <cstdio>
#include <thread>

#include "daemon/client/dashboard/dashboard_server.hpp"
#include "daemon/common/json_lines.hpp"

namespace quadcrl::daemon {

namespace {

// Serves in a thread while this one waits for SIGINT or SIGTERM (blocked in every thread, so
// that sigwait gets them and no handler runs amid the server's work).
void serve_until_signalled(DashboardServer& server) {
  sigset_t stop_signals;
  sigemptyset(&stop_signals);
  sigaddset(&stop_signals, SIGINT);
  sigaddset(&stop_signals, SIGTERM);
  pthread_sigmask(SIG_BLOCK, &stop_signals, nullptr);
  std::exception_ptr failure;
  std::thread serving([&] {
    try {
      server.run();
    } catch (...) {
      failure = std::current_exception();
    }
    ::kill(::getpid(), SIGTERM);  // wakes the sigwait below when the server stops by itself
  });
  int signal = 0;
  sigwait(&stop_signals, &signal);
  server.stop();
  serving.join();
  if (failure) std::rethrow_exception(failure);
}

}  // namespace

void add_dashboard_command(CLI::App& app) {
  auto config = std::make_shared<DashboardConfig>();
  config->socket = default_quadcrld_socket();
  CLI::App* c = app.add_subcommand(
      "dashboard", "Serve a live view of quadcrld's jobs on http://127.0.0.1:PORT (the URL with its token is printed)");
  c->add_option("--port", config->port, "TCP port on 127.0.0.1 (0: any free one)")
      ->capture_default_str()
      ->check(CLI::Range(0, 65535));
  c->add_option("--socket", config->socket, "quadcrld's control socket")->capture_default_str();
  c->callback([config] {
    DashboardServer server(*config);
    std::printf("quadcrl dashboard: open %s\n", server.url().c_str());
    std::fflush(stdout);
    serve_until_signalled(server);
  });
}

}  // namespace quadcrl::daemon
