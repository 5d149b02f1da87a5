#include "daemon/protocol.hpp"

#include <unistd.h>

#include <cstdlib>

#include <array>
#include <utility>

#include "daemon/spec_fields.hpp"

namespace quadcrl::daemon {

namespace {

constexpr std::array<std::pair<std::string_view, Command>, 8> kCommands{{{"submit", Command::kSubmit},
                                                                          {"status", Command::kStatus},
                                                                          {"list", Command::kList},
                                                                          {"cancel", Command::kCancel},
                                                                          {"watch", Command::kWatch},
                                                                          {"metrics", Command::kMetrics},
                                                                          {"checkpoint", Command::kCheckpoint},
                                                                          {"shutdown", Command::kShutdown}}};

// The fields each command takes besides "v" and "cmd".
bool takes_job(Command c) { return c != Command::kSubmit && c != Command::kList && c != Command::kShutdown; }
bool needs_job(Command c) { return takes_job(c) && c != Command::kStatus; }

Command parse_command(const nlohmann::json& request) {
  const auto cmd = request.find("cmd");
  if (cmd == request.end() || !cmd->is_string()) throw ProtocolError("bad_request", "the request needs a \"cmd\" string");
  for (const auto& [name, command] : kCommands)
    if (*cmd == name) return command;
  throw ProtocolError("unknown_command", "unknown command '" + cmd->get<std::string>().substr(0, 64) +
                                             "' (expected submit, status, list, cancel, watch, metrics, checkpoint or shutdown)");
}

void check_version(const nlohmann::json& request) {
  const auto v = request.find("v");
  if (v == request.end()) throw ProtocolError("bad_request", "the request needs \"v\": " + std::to_string(kProtocolVersion));
  if (!v->is_number_integer() || *v != kProtocolVersion)
    throw ProtocolError("unsupported_version", "this daemon speaks protocol version " + std::to_string(kProtocolVersion));
}

void refuse_unknown_fields(const nlohmann::json& request, Command command) {
  for (const auto& [key, value] : request.items()) {
    const bool known = key == "v" || key == "cmd" || (key == "job" && takes_job(command)) ||
                       (key == "spec" && command == Command::kSubmit) || (key == "rows" && command == Command::kMetrics);
    if (!known) throw ProtocolError("bad_field", key.substr(0, 64) + ": unknown field for this command");
  }
}

std::string socket_path_of(const char* variable, const std::string& daemon) {
  if (const char* s = std::getenv(variable); s && *s) return s;
  if (const char* d = std::getenv("RUNTIME_DIRECTORY"); d && *d) return std::string(d) + "/" + daemon + ".sock";
  if (::geteuid() == 0) return "/run/" + daemon + "/" + daemon + ".sock";
  if (const char* x = std::getenv("XDG_RUNTIME_DIR"); x && *x) return std::string(x) + "/" + daemon + ".sock";
  return "/tmp/" + daemon + "-" + std::to_string(::geteuid()) + ".sock";
}

}  // namespace

bool is_job_id(std::string_view id) {
  return id.size() > 4 && id.size() <= 36 && id.substr(0, 4) == "job-" &&
         id.find_first_not_of("abcdefghijklmnopqrstuvwxyz0123456789-") == std::string_view::npos;
}

nlohmann::json parse_request_object(std::string_view line, std::size_t max_bytes) {
  if (line.size() > max_bytes) throw ProtocolError("line_too_long", "a request line is at most " + std::to_string(max_bytes) + " bytes");
  nlohmann::json request = nlohmann::json::parse(line, nullptr, false);
  if (request.is_discarded()) throw ProtocolError("bad_json", "the request is not valid JSON");
  if (!request.is_object()) throw ProtocolError("bad_request", "the request must be a JSON object");
  check_version(request);
  return request;
}

Request parse_request(std::string_view line) {
  const nlohmann::json request = parse_request_object(line, kMaxLineBytes);
  Request r;
  r.command = parse_command(request);
  refuse_unknown_fields(request, r.command);
  try {
    if (takes_job(r.command)) {
      const auto job = request.find("job");
      if (job == request.end()) {
        if (needs_job(r.command)) throw FieldError("job", "required");
      } else if (!job->is_string() || !is_job_id(job->get<std::string>())) {
        throw FieldError("job", "must be a job id such as \"job-1\"");
      } else {
        r.job = job->get<std::string>();
      }
    }
    if (r.command == Command::kSubmit) {
      const auto spec = request.find("spec");
      if (spec == request.end()) throw FieldError("spec", "required");
      try {
        r.spec = job_spec_from_json(*spec);
      } catch (const FieldError& e) {
        throw ProtocolError("bad_field", "spec." + std::string(e.what()));
      }
    }
    if (r.command == Command::kMetrics) {
      JsonReader rows(request);
      rows.integer("rows", r.rows, 1, 10'000, "");
    }
  } catch (const FieldError& e) {
    throw ProtocolError("bad_field", e.what());
  }
  return r;
}

std::string default_socket_path() { return socket_path_of("QUADCRL_SOCKET", "quadcrld"); }

std::string default_soiam_socket_path() { return socket_path_of("SOIAMD_SOCKET", "soiamd"); }

std::string default_state_dir(const std::string& daemon) {
  if (const char* d = std::getenv("STATE_DIRECTORY"); d && *d) return d;
  if (::geteuid() == 0) return "/var/lib/" + daemon;
  if (const char* x = std::getenv("XDG_STATE_HOME"); x && *x) return std::string(x) + "/" + daemon;
  if (const char* h = std::getenv("HOME"); h && *h) return std::string(h) + "/.local/state/" + daemon;
  return "";
}

std::string ok_line(nlohmann::json body) {
  body["ok"] = true;
  return body.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace) + "\n";
}

std::string error_line(const std::string& code, const std::string& message) {
  const nlohmann::json body{{"ok", false}, {"error", {{"code", code}, {"message", message}}}};
  return body.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace) + "\n";
}

}  // namespace quadcrl::daemon
