#include "daemon/soiamd/soiam_protocol.hpp"

#include <array>
#include <cmath>
#include <stdexcept>

namespace quadcrl::daemon {

namespace {

using nlohmann::json;
using policy::soiam::kWindow;
using policy::soiam::Planes;
using policy::soiam::Sample;
using policy::soiam::Window;

constexpr std::array<CommandEntry<SoiamCommand>, 8> kCommands{{{"learn", SoiamCommand::kLearn, {"samples", "planes", "teacher_delay_steps"}},
                                                               {"recall", SoiamCommand::kRecall, {"window", "windows"}},
                                                               {"stats", SoiamCommand::kStats, {}},
                                                               {"save", SoiamCommand::kSave, {}},
                                                               {"load", SoiamCommand::kLoad, {"path"}},
                                                               {"reset", SoiamCommand::kReset, {}},
                                                               {"mode", SoiamCommand::kMode, {"mode"}},
                                                               {"shutdown", SoiamCommand::kShutdown, {}}}};

[[noreturn]] void bad_field(const std::string& field, const std::string& problem) {
  throw ProtocolError("bad_field", field + ": " + problem);
}

// A row of `values.size()` numbers, each finite and within ±limit[k].
template <std::size_t N>
void read_row(const json& row, const std::array<double, N>& limit, std::array<float, N>& values, const std::string& field) {
  if (!row.is_array() || row.size() != N) bad_field(field, "must be an array of " + std::to_string(N) + " numbers");
  for (std::size_t k = 0; k < N; ++k) {
    const json& v = row[k];
    const double x = v.is_number() ? v.get<double>() : NAN;
    if (!(std::abs(x) <= limit[k]))
      bad_field(field + "[" + std::to_string(k) + "]", "must be a finite number within ±" + std::to_string(static_cast<int>(limit[k])));
    values[k] = static_cast<float>(x);
  }
}

const json& array_field(const json& request, const char* name, std::size_t min, std::size_t max) {
  const json& a = request.at(name);
  if (!a.is_array() || a.size() < min || a.size() > max)
    bad_field(name, "must be an array of " + std::to_string(min) + " to " + std::to_string(max) + " rows");
  return a;
}

void read_samples(const json& request, SoiamRequest& out) {
  const auto planes = request.find("planes");
  out.planes = Planes::kBoth;
  if (planes != request.end()) {
    if (!planes->is_string()) bad_field("planes", "must be \"xy\", \"z\" or \"both\"");
    try {
      out.planes = policy::soiam::parse_planes(planes->get<std::string>());
    } catch (const std::invalid_argument&) {
      bad_field("planes", "must be \"xy\", \"z\" or \"both\"");
    }
  }
  out.teacher_delay_steps = -1;
  if (const auto delay = request.find("teacher_delay_steps"); delay != request.end()) {
    if (!delay->is_number_integer() || delay->get<std::int64_t>() < 0 || delay->get<std::int64_t>() > policy::soiam::kMaxTeacherDelaySteps)
      bad_field("teacher_delay_steps", "must be an integer in [0, " + std::to_string(policy::soiam::kMaxTeacherDelaySteps) + "]");
    out.teacher_delay_steps = delay->get<int>();
  }
  if (!request.contains("samples")) bad_field("samples", "required");
  const json& rows = array_field(request, "samples", kWindow, kMaxLearnSamples);
  constexpr std::array<double, 6> kLimits{kMaxPositionM, kMaxPositionM, kMaxPositionM, 1, 1, 1};
  out.samples.resize(rows.size());
  std::array<float, 6> v;
  for (std::size_t i = 0; i < rows.size(); ++i) {
    read_row(rows[i], kLimits, v, "samples[" + std::to_string(i) + "]");
    out.samples[i] = {v[0], v[1], v[2], v[3], v[4], v[5]};
  }
}

// Rows of [ex, ey, ez], or [ex, ey, ez, roll, pitch, vertical] with the commands flown at
// those steps (what a pool with the last command in its key needs); one form per window.
void read_window(const json& rows, Window& w, const std::string& field) {
  constexpr const char* kForm = "must be 3 rows [ex, ey, ez] or 3 rows [ex, ey, ez, roll, pitch, vertical], oldest first";
  if (!rows.is_array() || rows.size() != kWindow || !rows[0].is_array()) bad_field(field, kForm);
  const bool with_commands = rows[0].size() == 6;
  constexpr std::array<double, 3> kPositionLimits{kMaxPositionM, kMaxPositionM, kMaxPositionM};
  constexpr std::array<double, 6> kSampleLimits{kMaxPositionM, kMaxPositionM, kMaxPositionM, 1, 1, 1};
  for (int t = 0; t < kWindow; ++t) {
    const std::string row = field + "[" + std::to_string(t) + "]";
    if (with_commands) {
      std::array<float, 6> v;
      read_row(rows[t], kSampleLimits, v, row);
      w[t] = Sample{v[0], v[1], v[2], v[3], v[4], v[5]};
    } else {
      std::array<float, 3> v;
      read_row(rows[t], kPositionLimits, v, row);
      w[t] = Sample{v[0], v[1], v[2]};
    }
  }
}

void read_windows(const json& request, SoiamRequest& out) {
  const bool one = request.contains("window"), many = request.contains("windows");
  if (one == many) bad_field("window", "give either \"window\" or \"windows\"");
  out.batch = many;
  if (one) {
    out.windows.resize(1);
    read_window(request["window"], out.windows[0], "window");
    return;
  }
  const json& windows = array_field(request, "windows", 1, kMaxRecallWindows);
  out.windows.resize(windows.size());
  for (std::size_t i = 0; i < windows.size(); ++i) read_window(windows[i], out.windows[i], "windows[" + std::to_string(i) + "]");
}

void read_path(const json& request, SoiamRequest& out) {
  out.path.clear();
  const auto path = request.find("path");
  if (path == request.end()) return;
  if (!path->is_string() || path->get<std::string>().empty() || path->get<std::string>()[0] != '/')
    bad_field("path", "must be an absolute path");
  out.path = path->get<std::string>();
}

void read_mode(const json& request, SoiamRequest& out) {
  const auto mode = request.find("mode");
  out.has_mode = mode != request.end();
  if (!out.has_mode) return;
  if (!mode->is_string()) bad_field("mode", "must be \"learn\", \"recall\" or \"both\"");
  try {
    out.mode = parse_soiam_mode(mode->get<std::string>());
  } catch (const std::invalid_argument& e) {
    bad_field("mode", e.what());
  }
}

}  // namespace

const char* to_string(SoiamMode m) { return m == SoiamMode::kLearn ? "learn" : m == SoiamMode::kRecall ? "recall" : "both"; }

SoiamMode parse_soiam_mode(const std::string& name) {
  if (name == "learn") return SoiamMode::kLearn;
  if (name == "recall") return SoiamMode::kRecall;
  if (name == "both") return SoiamMode::kBoth;
  throw std::invalid_argument("mode must be learn, recall or both (not '" + name.substr(0, 64) + "')");
}

void parse_soiam_request(std::string_view line, SoiamRequest& out) {
  const json request = parse_request_object(line, kMaxSoiamLineBytes);
  out.command = parse_command(request, kCommands).command;
  switch (out.command) {
    case SoiamCommand::kLearn: read_samples(request, out); break;
    case SoiamCommand::kRecall: read_windows(request, out); break;
    case SoiamCommand::kLoad: read_path(request, out); break;
    case SoiamCommand::kMode: read_mode(request, out); break;
    default: break;
  }
}

}  // namespace quadcrl::daemon
