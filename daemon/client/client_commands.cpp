#include "daemon/client/client_commands.hpp"

#include <sys/socket.h>
#include <sys/un.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <iostream>
#include <memory>
#include <string>
#include <vector>

#include "daemon/client/progress.hpp"
#include "daemon/common/daemon_connection.hpp"
#include "daemon/common/json_lines.hpp"
#include "daemon/quadcrld/protocol.hpp"
#include "workers/jobs/command_options.hpp"

namespace quadcrl::daemon {

namespace {

struct ClientOptions {
  std::string socket = default_quadcrld_socket();
  bool json = false;
  std::string job;
};

void add_client_options(CLI::App& c, ClientOptions& o) {
  c.add_option("--socket", o.socket, "quadcrld's control socket")->capture_default_str();
  c.add_flag("--json", o.json, "Print the daemon's replies as JSON lines");
}

void add_job_argument(CLI::App& c, ClientOptions& o) { c.add_option("job", o.job, "Job id (job-N)")->required(); }

void print_json(const nlohmann::json& j) { std::cout << j.dump() << std::endl; }

void print_job_rows(const nlohmann::json& jobs) {
  std::printf("%-10s %-10s %-10s %-6s %7s %14s %12s %10s\n", "job", "state", "task", "mode", "workers", "env steps",
              "mean return", "steps/s");
  for (const nlohmann::json& j : jobs)
    std::printf("%-10s %-10s %-10s %-6s %7d %14lld %12.4f %10.0f%s\n", j["job"].get<std::string>().c_str(),
                j["state"].get<std::string>().c_str(), j["task"].get<std::string>().c_str(), j["mode"].get<std::string>().c_str(),
                j["workers"].get<int>(), j["env_steps"].get<long long>(), j["mean_return"].get<double>(),
                j["steps_per_s"].get<double>(), j.contains("error") ? ("  " + j["error"].get<std::string>()).c_str() : "");
}

// The fields of a "progress" event that the progress bar shows.
workers::UpdateReport report_from_progress_event(const nlohmann::json& event) {
  workers::UpdateReport r;
  r.counters.env_steps = event.value("env_steps", std::int64_t{0});
  r.counters.updates = event.value("updates", std::int64_t{0});
  r.counters.wall_s = event.value("wall_s", 0.0);
  r.mean_return = event.value("mean_return", 0.0);
  r.steps_per_s = event.value("steps_per_s", 0.0);
  return r;
}

// Follows a job to its end; returns the exit code (0 done, 1 failed or cancelled).
int watch_job(const ClientOptions& o) {
  DaemonConnection daemon(o.socket);
  nlohmann::json event = daemon.request({{"cmd", "watch"}, {"job", o.job}});
  if (o.json) print_json(event);
  ProgressBar bar(event.value("max_steps", std::int64_t{1}), event.value("env_steps", std::int64_t{0}),
                  event.value("max_seconds", 0.0));
  while (event.value("event", "") != "end") {
    event = daemon.next();
    if (o.json)
      print_json(event);
    else if (event["event"] == "progress")
      bar.update(report_from_progress_event(event));
    else if (event["event"] == "interrupted") {
      bar.finish();
      std::fprintf(stderr, "quadcrl watch: %s was interrupted (the daemon is stopping); it resumes when it restarts\n",
                   o.job.c_str());
      return 1;
    }
  }
  bar.finish();
  const std::string state = event.value("state", "");
  if (!o.json) {
    std::printf("%s %s after %lld env steps, %lld updates; last mean return %.4f\n", o.job.c_str(), state.c_str(),
                event.value("env_steps", 0LL), event.value("updates", 0LL), event.value("mean_return", 0.0));
    if (!event.value("error", "").empty()) std::printf("error: %s\n", event["error"].get<std::string>().c_str());
  }
  return state == "done" ? 0 : 1;
}

void add_submit(CLI::App& app) {
  auto o = std::make_shared<ClientOptions>();
  auto spec = std::make_shared<workers::JobSpec>();
  auto follow = std::make_shared<bool>(false);
  CLI::App* c = app.add_subcommand("submit", "Submit a training job to quadcrld (the options of train)");
  workers::add_job_options(*c, *spec);
  add_client_options(*c, *o);
  c->add_flag("--watch", *follow, "Then watch it to the end (exit code 1 if it fails)");
  c->callback([o, spec, follow] {
    for (std::string* path : {&spec->resume, &spec->warm_start, &spec->hostfile})  // the daemon's cwd differs
      if (!path->empty()) *path = std::filesystem::absolute(*path).string();
    DaemonConnection daemon(o->socket);
    const nlohmann::json reply = daemon.request({{"cmd", "submit"}, {"spec", to_json(*spec)}});
    if (o->json)
      print_json(reply);
    else
      std::printf("%s %s; its folder: %s\n", reply["job"].get<std::string>().c_str(), reply["state"].get<std::string>().c_str(),
                  reply["dir"].get<std::string>().c_str());
    if (!*follow) return;
    o->job = reply["job"];
    if (const int code = watch_job(*o); code != 0) throw CLI::RuntimeError(code);
  });
}

void add_status_and_list(CLI::App& app) {
  auto o = std::make_shared<ClientOptions>();
  CLI::App* status = app.add_subcommand("status", "One job in detail, or all jobs");
  add_client_options(*status, *o);
  status->add_option("job", o->job, "Job id (job-N); all jobs without it");
  status->callback([o] {
    DaemonConnection daemon(o->socket);
    nlohmann::json request{{"cmd", "status"}};
    if (!o->job.empty()) request["job"] = o->job;
    const nlohmann::json reply = daemon.request(request);
    if (o->json)
      print_json(reply);
    else if (reply.contains("jobs"))
      print_job_rows(reply["jobs"]);
    else
      std::cout << reply["job"].dump(2) << '\n';
  });
  auto l = std::make_shared<ClientOptions>();
  CLI::App* list = app.add_subcommand("list", "All jobs, one line each");
  add_client_options(*list, *l);
  list->callback([l] {
    DaemonConnection daemon(l->socket);
    const nlohmann::json reply = daemon.request({{"cmd", "list"}});
    if (l->json)
      print_json(reply);
    else
      print_job_rows(reply["jobs"]);
  });
}

// A metrics.csv value: integers (env steps, updates) in full, the rest to 6 digits.
std::string metric_text(double v) {
  char text[32];
  if (v == std::floor(v) && std::fabs(v) < 1e15)
    std::snprintf(text, sizeof text, "%lld", static_cast<long long>(v));
  else
    std::snprintf(text, sizeof text, "%.6g", v);
  return text;
}

// The columns right-aligned, each at least 10 wide.
void print_metrics_table(const nlohmann::json& reply) {
  std::vector<int> widths;
  for (const nlohmann::json& column : reply["columns"]) {
    const std::string name = column.get<std::string>();
    widths.push_back(std::max<int>(static_cast<int>(name.size()), 10));
    std::printf("%s%*s", widths.size() > 1 ? " " : "", widths.back(), name.c_str());
  }
  std::printf("\n");
  for (const nlohmann::json& row : reply["rows"]) {
    for (std::size_t i = 0; i < row.size() && i < widths.size(); ++i)
      std::printf("%s%*s", i > 0 ? " " : "", widths[i], metric_text(row[i].get<double>()).c_str());
    std::printf("\n");
  }
}

void add_metrics(CLI::App& app) {
  auto o = std::make_shared<ClientOptions>();
  auto rows = std::make_shared<int>(Request{}.rows);
  CLI::App* c = app.add_subcommand("metrics", "The last rows of a job's metrics.csv, as a table");
  add_client_options(*c, *o);
  add_job_argument(*c, *o);
  c->add_option("--rows", *rows, "How many of the last rows (the daemon allows 1 to 10,000)")->capture_default_str();
  c->callback([o, rows] {
    DaemonConnection daemon(o->socket);
    const nlohmann::json reply = daemon.request({{"cmd", "metrics"}, {"job", o->job}, {"rows", *rows}});
    if (o->json)
      print_json(reply);
    else
      print_metrics_table(reply);
  });
}

// The line a job command prints for its reply.
std::string job_command_outcome(const std::string& command, const nlohmann::json& reply) {
  if (command == "cancel") return reply["state"].get<std::string>();
  return command == "forget" ? "forgotten" : "checkpoint requested";
}

// cancel, forget, checkpoint, watch: a job id and one request.
void add_job_commands(CLI::App& app) {
  for (const auto& [name, help] : {std::pair{"cancel", "Cancel a job (a running one checkpoints first)"},
                                   std::pair{"forget",
                                             "Remove a finished job: its record and its folder (checkpoints, logs) "
                                             "are deleted"},
                                   std::pair{"checkpoint", "Ask a running job to write a checkpoint now"},
                                   std::pair{"watch", "Follow a job's progress to its end (exit code 1 if it fails)"}}) {
    auto o = std::make_shared<ClientOptions>();
    CLI::App* c = app.add_subcommand(name, help);
    add_client_options(*c, *o);
    add_job_argument(*c, *o);
    const std::string command = name;
    c->callback([o, command] {
      if (command == "watch") {
        if (const int code = watch_job(*o); code != 0) throw CLI::RuntimeError(code);
        return;
      }
      DaemonConnection daemon(o->socket);
      const nlohmann::json reply = daemon.request({{"cmd", command}, {"job", o->job}});
      if (o->json)
        print_json(reply);
      else
        std::printf("%s: %s\n", o->job.c_str(), job_command_outcome(command, reply).c_str());
    });
  }
  auto o = std::make_shared<ClientOptions>();
  CLI::App* c = app.add_subcommand("shutdown", "Stop quadcrld (running jobs checkpoint and resume at its next start)");
  add_client_options(*c, *o);
  c->callback([o] {
    DaemonConnection daemon(o->socket);
    const nlohmann::json reply = daemon.request({{"cmd", "shutdown"}});
    if (o->json) print_json(reply);
  });
}

}  // namespace

void add_client_commands(CLI::App& app) {
  add_submit(app);
  add_status_and_list(app);
  add_job_commands(app);
  add_metrics(app);
}

}  // namespace quadcrl::daemon
