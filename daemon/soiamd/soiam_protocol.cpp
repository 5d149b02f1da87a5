#include "daemon/soiamd/soiam_protocol.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <initializer_list>
#include <span>
#include <stdexcept>

namespace quadcrl::daemon {

namespace {

using nlohmann::json;
using policy::soiam::kWindow;
using policy::soiam::Planes;
using policy::soiam::Sample;
using policy::soiam::Window;

constexpr std::array<CommandEntry<SoiamCommand>, 8> kCommands{
    {{"learn", SoiamCommand::kLearn, {"samples", "planes", "teacher_delay_steps"}},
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
void read_row(const json& row, std::span<const double> limit, std::span<float> values, const std::string& field) {
  const std::size_t n = values.size();
  if (!row.is_array() || row.size() != n) bad_field(field, "must be an array of " + std::to_string(n) + " numbers");
  for (std::size_t k = 0; k < n; ++k) {
    const json& v = row[k];
    const double x = v.is_number() ? v.get<double>() : NAN;
    if (!(std::abs(x) <= limit[k]))
      bad_field(field + "[" + std::to_string(k) + "]",
                "must be a finite number within ±" + std::to_string(static_cast<int>(limit[k])));
    values[k] = static_cast<float>(x);
  }
}

// One sample row of `size` values (3, 6 or 9): [ex, ey, ez], then [roll, pitch, vertical]
// (the commands flown), then [mean_roll, mean_pitch, mean_vertical] (their running mean
// before); positions within ±100 m, commands within ±1. What a row leaves out is 0.
Sample read_sample(const json& row, std::size_t size, const std::string& field) {
  constexpr std::array<double, 9> kLimits{kMaxPositionM, kMaxPositionM, kMaxPositionM, 1, 1, 1, 1, 1, 1};
  std::array<float, 9> v{};
  read_row(row, std::span(kLimits).first(size), std::span(v).first(size), field);
  return {v[0], v[1], v[2], v[3], v[4], v[5], v[6], v[7], v[8]};
}

// The row size of a list of rows: its first row's, which must be one of `sizes`.
std::size_t row_size(const json& rows, std::initializer_list<std::size_t> sizes, const std::string& field, const char* form) {
  const std::size_t n = rows.empty() || !rows[0].is_array() ? 0 : rows[0].size();
  if (std::find(sizes.begin(), sizes.end(), n) == sizes.end()) bad_field(field, form);
  return n;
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
    if (!delay->is_number_integer() || delay->get<std::int64_t>() < 0 ||
        delay->get<std::int64_t>() > policy::soiam::kMaxTeacherDelaySteps)
      bad_field("teacher_delay_steps", "must be an integer in [0, " + std::to_string(policy::soiam::kMaxTeacherDelaySteps) + "]");
    out.teacher_delay_steps = delay->get<int>();
  }
  if (!request.contains("samples")) bad_field("samples", "required");
  const json& rows = array_field(request, "samples", kWindow, kMaxLearnSamples);
  const std::size_t size =
      row_size(rows, {6, 9}, "samples[0]",
               "must be [ex, ey, ez, roll, pitch, vertical] or that and [mean_roll, mean_pitch, mean_vertical]");
  out.samples.resize(rows.size());
  for (std::size_t i = 0; i < rows.size(); ++i) out.samples[i] = read_sample(rows[i], size, "samples[" + std::to_string(i) + "]");
}

// 3 rows, oldest first, all [ex, ey, ez], or with the commands flown at those steps, or with
// those and their running means (what a pool with a command key needs).
void read_window(const json& rows, Window& w, const std::string& field) {
  constexpr const char* kForm =
      "must be 3 rows [ex, ey, ez], [ex, ey, ez, roll, pitch, vertical] or that and [mean_roll, mean_pitch, mean_vertical], "
      "oldest first";
  if (!rows.is_array() || rows.size() != kWindow) bad_field(field, kForm);
  const std::size_t size = row_size(rows, {3, 6, 9}, field, kForm);
  for (int t = 0; t < kWindow; ++t) w[t] = read_sample(rows[t], size, field + "[" + std::to_string(t) + "]");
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
    case SoiamCommand::kLearn:
      read_samples(request, out);
      break;
    case SoiamCommand::kRecall:
      read_windows(request, out);
      break;
    case SoiamCommand::kLoad:
      read_path(request, out);
      break;
    case SoiamCommand::kMode:
      read_mode(request, out);
      break;
    default:
      break;
  }
}

}  // namespace quadcrl::daemon
