// soiamd's requests (docs/protocol.md, "soiamd"), parsed strictly: unknown fields, wrong
// types, non-finite numbers and sizes out of range are refused with the field named.
#pragma once

#include <cstddef>
#include <string>
#include <string_view>
#include <vector>

#include "daemon/common/json_lines.hpp"
#include "policy/soiam/data_pool.hpp"

namespace quadcrl::daemon {

enum class SoiamCommand { kLearn, kRecall, kStats, kSave, kLoad, kReset, kMode, kShutdown };
// What soiamd answers: learn requests, recall requests, or both.
enum class SoiamMode { kLearn, kRecall, kBoth };

inline constexpr std::size_t kMaxLearnSamples = 20'000;     // per learn request
inline constexpr std::size_t kMaxRecallWindows = 1'000;     // per recall request
inline constexpr std::size_t kMaxSoiamLineBytes = 4 << 20;  // a request line: 20,000 samples fit
inline constexpr double kMaxPositionM = 100.0;              // |ex|, |ey|, |ez| of a sample or window

struct SoiamRequest {
  SoiamCommand command = SoiamCommand::kStats;
  std::vector<policy::soiam::Sample> samples;                   // learn
  policy::soiam::Planes planes = policy::soiam::Planes::kBoth;  // learn
  int teacher_delay_steps = -1;                // learn: the teacher's delay as the client estimated it (-1: not given)
  std::vector<policy::soiam::Window> windows;  // recall (positions, and the commands flown if given)
  bool batch = false;                          // recall: "windows" (reply "commands") rather than "window"
  std::string path;                            // load: empty for the memory file
  bool has_mode = false;                       // mode: set it (to `mode`) rather than ask
  SoiamMode mode = SoiamMode::kBoth;
};

// Parses into `out`, reusing its vectors (recall is the hot path). Throws ProtocolError:
// line_too_long, bad_json, bad_request, unsupported_version, unknown_command, bad_field.
void parse_soiam_request(std::string_view line, SoiamRequest& out);

const char* to_string(SoiamMode mode);
// Throws std::invalid_argument for anything but learn, recall or both.
SoiamMode parse_soiam_mode(const std::string& name);

}  // namespace quadcrl::daemon
