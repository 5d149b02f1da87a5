#include "daemon/common/json_lines.hpp"

#include <unistd.h>

#include <cstdlib>

namespace quadcrl::daemon {

namespace detail {

const std::string& command_name(const nlohmann::json& request) {
  const auto cmd = request.find("cmd");
  if (cmd == request.end() || !cmd->is_string()) throw ProtocolError("bad_request", "the request needs a \"cmd\" string");
  return cmd->get_ref<const std::string&>();
}

void unknown_command(const std::string& name, const std::string& expected) {
  throw ProtocolError("unknown_command", "unknown command '" + name.substr(0, 64) + "' (expected " + expected + ")");
}

void refuse_unknown_fields(const nlohmann::json& request, std::span<const std::string_view> fields) {
  for (const auto& [key, value] : request.items()) {
    if (key == "v" || key == "cmd") continue;
    bool known = false;
    for (std::string_view f : fields) known = known || (!f.empty() && key == f);
    if (!known) throw ProtocolError("bad_field", key.substr(0, 64) + ": unknown field for this command");
  }
}

}  // namespace detail

nlohmann::json parse_request_object(std::string_view line, std::size_t max_bytes) {
  if (line.size() > max_bytes) throw ProtocolError("line_too_long", "a request line is at most " + std::to_string(max_bytes) + " bytes");
  nlohmann::json request = nlohmann::json::parse(line, nullptr, false);
  if (request.is_discarded()) throw ProtocolError("bad_json", "the request is not valid JSON");
  if (!request.is_object()) throw ProtocolError("bad_request", "the request must be a JSON object");
  const auto v = request.find("v");
  if (v == request.end()) throw ProtocolError("bad_request", "the request needs \"v\": " + std::to_string(kProtocolVersion));
  if (!v->is_number_integer() || *v != kProtocolVersion)
    throw ProtocolError("unsupported_version", "this daemon speaks protocol version " + std::to_string(kProtocolVersion));
  return request;
}

std::string ok_line(nlohmann::json body) {
  body["ok"] = true;
  return body.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace) + "\n";
}

std::string error_line(const std::string& code, const std::string& message) {
  const nlohmann::json body{{"ok", false}, {"error", {{"code", code}, {"message", message}}}};
  return body.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace) + "\n";
}

std::string default_socket_path(const std::string& daemon, const char* variable) {
  if (const char* s = std::getenv(variable); s && *s) return s;
  if (const char* d = std::getenv("RUNTIME_DIRECTORY"); d && *d) return std::string(d) + "/" + daemon + ".sock";
  if (::geteuid() == 0) return "/run/" + daemon + "/" + daemon + ".sock";
  if (const char* x = std::getenv("XDG_RUNTIME_DIR"); x && *x) return std::string(x) + "/" + daemon + ".sock";
  return "/tmp/" + daemon + "-" + std::to_string(::geteuid()) + ".sock";
}

std::string default_state_dir(const std::string& daemon) {
  if (const char* d = std::getenv("STATE_DIRECTORY"); d && *d) return d;
  if (::geteuid() == 0) return "/var/lib/" + daemon;
  if (const char* x = std::getenv("XDG_STATE_HOME"); x && *x) return std::string(x) + "/" + daemon;
  if (const char* h = std::getenv("HOME"); h && *h) return std::string(h) + "/.local/state/" + daemon;
  return "";
}

}  // namespace quadcrl::daemon
