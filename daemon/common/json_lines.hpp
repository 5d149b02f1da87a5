// What every request and reply of quadcrld and soiamd is (docs/protocol.md): one line of
// JSON over a Unix stream socket. A request is an object {"v": 1, "cmd": ..., ...}; a reply
// is {"ok": true, ...} or {"ok": false, "error": {"code": ..., "message": ...}}. Each daemon
// lists its commands once, in a table of CommandEntry: the name, the command and the fields
// it takes; parse_command() finds the command and refuses every field it does not take.
#pragma once

#include <array>
#include <concepts>
#include <cstddef>
#include <span>
#include <stdexcept>
#include <string>
#include <string_view>

#include <nlohmann/json.hpp>

namespace quadcrl::daemon {

inline constexpr int kProtocolVersion = 1;

// A request the daemon refuses; `code` is one of the codes of docs/protocol.md.
struct ProtocolError : std::runtime_error {
  ProtocolError(std::string code, const std::string& message) : std::runtime_error(message), code(std::move(code)) {}
  std::string code;
};

// A line of at most `max_bytes` holding a JSON object with "v": 1, no key given twice in
// any of its objects. Throws ProtocolError: line_too_long, bad_json, bad_field (a duplicate
// key, named by its path: "spec.seed"), bad_request, unsupported_version.
nlohmann::json parse_request_object(std::string_view line, std::size_t max_bytes);

template <class Command>
struct CommandEntry {
  std::string_view name;
  Command command;
  std::array<std::string_view, 4> fields{};  // what it takes besides "v" and "cmd"
};

// A field's name as an error message shows it: as it is when it is a plain name of at most
// 64 characters, else JSON-quoted (so "\u0000" shows instead of cutting the message short).
std::string printable_field(const std::string& name);

namespace detail {
const std::string& command_name(const nlohmann::json& request);
[[noreturn]] void unknown_command(const std::string& name, const std::string& expected);
void refuse_unknown_fields(const nlohmann::json& request, std::span<const std::string_view> fields);
}  // namespace detail

// The entry `request`'s "cmd" names. Throws ProtocolError: bad_request (no "cmd" string),
// unknown_command, bad_field (a field that command does not take).
template <class Command, std::size_t N>
const CommandEntry<Command>& parse_command(const nlohmann::json& request, const std::array<CommandEntry<Command>, N>& table) {
  const std::string& name = detail::command_name(request);
  for (const CommandEntry<Command>& entry : table) {
    if (name != entry.name) continue;
    detail::refuse_unknown_fields(request, entry.fields);
    return entry;
  }
  std::string expected;
  for (std::size_t k = 0; k < N; ++k) expected += (k == 0 ? "" : k + 1 == N ? " or " : ", ") + std::string(table[k].name);
  detail::unknown_command(name, expected);
}

// One reply line each, newline included.
std::string ok_line(nlohmann::json body = nlohmann::json::object());
std::string error_line(const std::string& code, const std::string& message);

// A JSON object written straight into text, for a reply of thousands of objects (a daemon's
// job list), where building a json value of each costs more than the rest of the request.
// Keys are the caller's literals, written as they are; strings are escaped as ok_line()
// escapes them; a number that is not finite is written null. Closed by its destructor.
class JsonObjectWriter {
 public:
  explicit JsonObjectWriter(std::string& out) : out_(out) { out_ += '{'; }
  ~JsonObjectWriter() { out_ += '}'; }
  JsonObjectWriter(const JsonObjectWriter&) = delete;
  JsonObjectWriter& operator=(const JsonObjectWriter&) = delete;

  JsonObjectWriter& field(std::string_view key, std::string_view value);
  JsonObjectWriter& field(std::string_view key, double value);
  JsonObjectWriter& field(std::string_view key, std::integral auto value) {
    start(key);
    out_ += std::to_string(value);
    return *this;
  }

 private:
  void start(std::string_view key);
  std::string& out_;
  bool first_ = true;
};

// Where a daemon's clients meet it by default: $<variable>, else $RUNTIME_DIRECTORY/<daemon>.sock
// (systemd), else /run/<daemon>/<daemon>.sock for root and $XDG_RUNTIME_DIR/<daemon>.sock (or
// /tmp/<daemon>-<uid>.sock) for anyone else.
std::string default_socket_path(const std::string& daemon, const char* variable);
inline std::string default_quadcrld_socket() { return default_socket_path("quadcrld", "QUADCRL_SOCKET"); }
inline std::string default_soiamd_socket() { return default_socket_path("soiamd", "SOIAMD_SOCKET"); }
// A daemon's state directory: $STATE_DIRECTORY (systemd), else /var/lib/quadcrl/<daemon> for root,
// $XDG_STATE_HOME/<daemon> or ~/.local/state/<daemon> for anyone else; empty without HOME.
std::string default_state_dir(const std::string& daemon);

}  // namespace quadcrl::daemon
