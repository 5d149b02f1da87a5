#include "daemon/common/json_lines.hpp"

#include <unistd.h>

#include <charconv>
#include <cmath>
#include <cstdlib>
#include <functional>
#include <set>
#include <vector>

namespace quadcrl::daemon {

namespace {

// Finds the first key given twice in an object, while the parser reads the line.
class DuplicateKeyFinder {
 public:
  bool operator()(int, nlohmann::json::parse_event_t event, nlohmann::json& parsed) {
    using Event = nlohmann::json::parse_event_t;
    if (event == Event::object_start || event == Event::array_start) frames_.push_back({event == Event::object_start, {}, {}});
    if ((event == Event::object_end || event == Event::array_end) && !frames_.empty()) frames_.pop_back();
    if (event == Event::key && !frames_.empty()) {
      Frame& f = frames_.back();
      f.key = parsed.get<std::string>();
      if (!f.keys.insert(f.key).second && duplicate_.empty()) duplicate_ = path();
    }
    return true;
  }
  const std::string& duplicate() const { return duplicate_; }

 private:
  struct Frame {
    bool object;
    std::set<std::string> keys;
    std::string key;  // the key being read (objects only)
  };
  std::string path() const {
    std::string p;
    for (const Frame& f : frames_) {
      if (!f.object) continue;
      if (!p.empty()) p += '.';
      p += printable_field(f.key);
    }
    return p;
  }
  std::vector<Frame> frames_;
  std::string duplicate_;
};

}  // namespace

std::string printable_field(const std::string& name) {
  const bool plain =
      !name.empty() && name.size() <= 64 &&
      name.find_first_not_of("abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789_-.") == std::string::npos;
  if (plain) return name;
  return nlohmann::json(name.substr(0, 64)).dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
}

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
    if (!known) throw ProtocolError("bad_field", printable_field(key) + ": unknown field for this command");
  }
}

}  // namespace detail

nlohmann::json parse_request_object(std::string_view line, std::size_t max_bytes) {
  if (line.size() > max_bytes)
    throw ProtocolError("line_too_long", "a request line is at most " + std::to_string(max_bytes) + " bytes");
  DuplicateKeyFinder duplicates;
  nlohmann::json request = nlohmann::json::parse(line, std::ref(duplicates), false);
  if (request.is_discarded()) throw ProtocolError("bad_json", "the request is not valid JSON");
  if (!duplicates.duplicate().empty()) throw ProtocolError("bad_field", duplicates.duplicate() + ": given twice");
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

void JsonObjectWriter::start(std::string_view key) {
  if (!first_) out_ += ',';
  first_ = false;
  out_ += '"';
  out_ += key;
  out_ += "\":";
}

JsonObjectWriter& JsonObjectWriter::field(std::string_view key, std::string_view value) {
  start(key);
  out_ += nlohmann::json(value).dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
  return *this;
}

JsonObjectWriter& JsonObjectWriter::field(std::string_view key, double value) {
  start(key);
  if (!std::isfinite(value)) {
    out_ += "null";
    return *this;
  }
  char text[32];
  // The shortest text that reads back the same double (32 bytes hold any).
  out_.append(text, std::to_chars(text, text + sizeof text, value).ptr);
  return *this;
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
  if (::geteuid() == 0) return "/var/lib/quadcrl/" + daemon;  // where the units keep it
  if (const char* x = std::getenv("XDG_STATE_HOME"); x && *x) return std::string(x) + "/" + daemon;
  if (const char* h = std::getenv("HOME"); h && *h) return std::string(h) + "/.local/state/" + daemon;
  return "";
}

}  // namespace quadcrl::daemon
