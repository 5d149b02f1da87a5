#include "daemon/soiamd/soiam_client.hpp"

#include <charconv>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <filesystem>
#include <functional>
#include <iostream>
#include <memory>
#include <stdexcept>

#include "daemon/common/json_lines.hpp"

namespace quadcrl::daemon {

namespace {

using policy::soiam::Planes;
using policy::soiam::Sample;

void append_number(std::string& out, float x) {
  if (!std::isfinite(x)) throw std::invalid_argument("soiamd: a recall window holds a non-finite value");
  char digits[32];
  const auto [end, error] = std::to_chars(digits, digits + sizeof digits, x);  // shortest: the float round-trips
  out.append(digits, end);
}

struct SoiamOptions {
  std::string socket = default_soiamd_socket();
  bool json = false;
};

void add_options(CLI::App& c, SoiamOptions& o) {
  c.add_option("--socket", o.socket, "soiamd's socket")->capture_default_str();
  c.add_flag("--json", o.json, "Print the daemon's reply as a JSON line");
}

std::string saved_at(const nlohmann::json& stats) {
  if (!stats["last_save_unix"].is_number()) return "not saved since soiamd started";
  const std::time_t t = static_cast<std::time_t>(stats["last_save_unix"].get<double>());
  char text[64];
  std::strftime(text, sizeof text, "%Y-%m-%d %H:%M:%S", std::localtime(&t));
  return std::string("saved ") + text;
}

void print_stats(const nlohmann::json& s) {
  std::printf("mode %s; memory %s (%s%s)\n", s["mode"].get<std::string>().c_str(), s["memory_file"].get<std::string>().c_str(),
              saved_at(s).c_str(), s["unsaved_changes"].get<bool>() ? ", unsaved changes" : "");
  std::printf("%-8s %8s %8s %9s %12s\n", "network", "nodes", "edges", "clusters", "inputs");
  for (const auto& [name, n] : s["networks"].items())
    std::printf("%-8s %8lld %8lld %9lld %12lld\n", name.c_str(), n["nodes"].get<long long>(), n["edges"].get<long long>(),
                n["clusters"].get<long long>(), n["inputs"].get<long long>());
}

// One request per command; `print` shows the reply when --json is not given.
CLI::App* add_command(CLI::App& soiam, const std::string& name, const std::string& help,
                      const std::function<nlohmann::json()>& make_request, void (*print)(const nlohmann::json&)) {
  auto o = std::make_shared<SoiamOptions>();
  CLI::App* c = soiam.add_subcommand(name, help);
  add_options(*c, *o);
  c->callback([o, make_request, print] {
    SoiamClient client(o->socket);
    const nlohmann::json reply = client.request(make_request());
    if (o->json)
      std::cout << reply.dump() << std::endl;
    else
      print(reply);
  });
  return c;
}

}  // namespace

SoiamClient::SoiamClient(const std::string& socket_path) : connection_(socket_path, "soiamd", "SOIAMD_SOCKET") {}

nlohmann::json SoiamClient::request(nlohmann::json r) { return connection_.request(std::move(r)); }

bool SoiamClient::recall(const policy::soiam::Window& window, policy::soiam::Recalled& out) {
  line_.assign(R"({"v":1,"cmd":"recall","window":[)");
  for (const Sample& s : window) {
    line_ += '[';
    append_number(line_, s.ex);
    line_ += ',';
    append_number(line_, s.ey);
    line_ += ',';
    append_number(line_, s.ez);
    for (const float command : {s.roll, s.pitch, s.vertical, s.mean_roll, s.mean_pitch, s.mean_vertical}) {
      line_ += ',';
      append_number(line_, command);
    }
    line_ += "],";
  }
  line_.back() = ']';
  line_ += "}\n";
  nlohmann::json reply;
  try {
    reply = connection_.request_line(line_);
  } catch (const DaemonRefusal& e) {
    if (e.code == "empty_memory") return false;
    throw;
  }
  const nlohmann::json& command = reply.at("command");
  out.roll = command.at(0).get<float>();
  out.pitch = command.at(1).get<float>();
  out.vertical = command.at(2).get<float>();
  out.fine_xy = reply.at("fine_xy").get<bool>();
  out.fine_z = reply.at("fine_z").get<bool>();
  return true;
}

policy::soiam::DemonstrationLearned SoiamClient::learn(std::span<const Sample> samples, Planes planes, int teacher_delay_steps) {
  nlohmann::json rows = nlohmann::json::array();
  for (const Sample& s : samples)
    rows.push_back({s.ex, s.ey, s.ez, s.roll, s.pitch, s.vertical, s.mean_roll, s.mean_pitch, s.mean_vertical});
  nlohmann::json r{{"cmd", "learn"}, {"samples", std::move(rows)}, {"planes", planes_name(planes)}};
  if (teacher_delay_steps >= 0) r["teacher_delay_steps"] = teacher_delay_steps;
  const nlohmann::json reply = request(std::move(r));
  return {reply.at("windows").get<int>(), reply.at("fine").get<int>()};
}

CLI::App& add_soiam_commands(CLI::App& app) {
  CLI::App& soiam = *app.add_subcommand("soiam", "Talk to soiamd, the SOIAM memory service");
  soiam.require_subcommand(1);
  add_command(
      soiam, "stats", "The memory's networks, mode and last save",
      [] {
        return nlohmann::json{{"cmd", "stats"}};
      },
      print_stats);
  add_command(
      soiam, "save", "Save the memory to soiamd's memory file now",
      [] {
        return nlohmann::json{{"cmd", "save"}};
      },
      [](const nlohmann::json& r) {
        std::printf("saved %s (%lld bytes)\n", r["saved"].get<std::string>().c_str(), r["bytes"].get<long long>());
      });
  auto path = std::make_shared<std::string>();
  add_command(
      soiam, "load", "Replace the memory with a memory file's (default: soiamd's own)",
      [path] {
        nlohmann::json r{{"cmd", "load"}};
        if (!path->empty()) r["path"] = std::filesystem::absolute(*path).string();  // soiamd's cwd differs
        return r;
      },
      [](const nlohmann::json& r) { std::printf("loaded %s\n", r["loaded"].get<std::string>().c_str()); })
      ->add_option("--path", *path, "A memory file (.soim)");
  add_command(
      soiam, "reset", "Forget everything learned (the memory file stays until the next save)",
      [] {
        return nlohmann::json{{"cmd", "reset"}};
      },
      [](const nlohmann::json&) { std::printf("memory reset\n"); });
  auto mode = std::make_shared<std::string>();
  add_command(
      soiam, "mode", "Show or set what soiamd does: learn, recall or both",
      [mode] {
        nlohmann::json r{{"cmd", "mode"}};
        if (!mode->empty()) r["mode"] = *mode;
        return r;
      },
      [](const nlohmann::json& r) { std::printf("mode %s\n", r["mode"].get<std::string>().c_str()); })
      ->add_option("mode", *mode, "learn | recall | both")
      ->check(CLI::IsMember({"learn", "recall", "both"}));
  add_command(
      soiam, "shutdown", "Save the memory and stop soiamd",
      [] {
        return nlohmann::json{{"cmd", "shutdown"}};
      },
      [](const nlohmann::json&) { std::printf("soiamd is stopping\n"); });
  return soiam;
}

}  // namespace quadcrl::daemon
