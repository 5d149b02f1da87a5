// The data pool of thesis §3.3.2 (Fig. 3.2): four associative memories — coarse XY and Z,
// learned incrementally from demonstrations over the full command range, and fine XY′ and
// Z′, learned only from finely tuned commands (|command| ≤ 0.34) and not part of the
// incremental cycle — and the associative data manager that recalls from the fine set when
// the position error is below 0.3 m and from the coarse set otherwise (per plane: XY by the
// horizontal error, Z by the vertical one; a still empty fine memory falls back to coarse).
//
// Keys are windows of ω = 3 successive position errors (m, oldest first); values the
// matching windows of AR.Drone commands ([roll, pitch] for XY, [vertical speed] for Z, each in
// [−1, 1]); recall returns the newest command of the window. Not thread-safe.
#pragma once

#include <array>

#include "policy/soiam/memory_file.hpp"

namespace quadcrl::policy::soiam {

inline constexpr int kWindow = 3;  // ω

struct PoolConfig {
  SoinnConfig soinn;
  double fine_radius_m = 0.3;   // the manager's switch
  double fine_command = 0.34;   // the fine sets' command range
  double position_scale_m = 0.5;  // key group scale
  double command_scale = 0.2;     // value group scale
  void validate() const;
};

// One time step: position error (target − position, m) and the pilot's command.
struct Sample {
  float ex = 0, ey = 0, ez = 0;
  float roll = 0, pitch = 0, vertical = 0;
};
using Window = std::array<Sample, kWindow>;  // oldest first

struct Recalled {
  float roll = 0, pitch = 0, vertical = 0;
  bool fine_xy = false, fine_z = false;  // which set answered
};

enum class Set { kCoarse, kFine };

class DataPool {
 public:
  explicit DataPool(const PoolConfig& config);
  // From a memory file's four networks ("xy", "z", "xy_fine", "z_fine").
  DataPool(const PoolConfig& config, NamedMemories memories);

  // Learns one window into the coarse set, or into the fine set (only windows whose every
  // command is within the fine range are accepted there; returns whether it was learned).
  bool learn(const Window& window, Set set = Set::kCoarse);
  // The command for the current window; false until the coarse memories hold something.
  bool recall(const Window& window, Recalled& out) const;

  const NamedMemories& memories() const { return memories_; }
  const PoolConfig& config() const { return config_; }

 private:
  AssociativeMemory& memory(int index) { return memories_[index].second; }
  const AssociativeMemory& memory(int index) const { return memories_[index].second; }

  PoolConfig config_;
  NamedMemories memories_;  // xy, z, xy_fine, z_fine
};

}  // namespace quadcrl::policy::soiam
