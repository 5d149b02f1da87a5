// The data pool of thesis §3.3.2 (Fig. 3.2): coarse XY and Z memories, learned
// incrementally from demonstrations over the full command range, and fine XY′ and Z′
// memories, learned only from finely tuned commands (|command| ≤ 0.34) and not part of the
// incremental cycle — and the associative data manager that recalls from the fine set when
// the position error is below 0.3 m and from the coarse set otherwise (per plane: XY by the
// horizontal error, Z by the vertical one; a still empty fine memory falls back to coarse).
//
// Each plane's memory holds one SOIAM per axis — x (answering pitch), y (roll), z (vertical
// speed) — all learned from the same demonstrations. One joint XY network, as the thesis
// draws it, needs a 6-D key, and its nearest nodes were measured to land ~0.1 m apart along
// an axis (a staircase of commands: a 180-s hover had 14.2 / 16.6 m·s of absement on x / y,
// against 7.9 / 9.1 with one memory per axis; docs/results.md); per axis the key is 3-D.
//
// Keys are windows of ω = 3 successive positions (m, oldest first), encoded as the newest
// position and the two steps between them (each group with its own scale, §3.3.1); values
// the matching windows of AR.Drone commands in [−1, 1]; recall returns the newest command of
// the window.
//
// Beyond the thesis (PoolOptions, memory_file.hpp): the teacher's reaction delay
// undone (each command paired with the positions d steps before it, so recall acts without
// the teacher's delay; d estimated by teacher_delay.hpp), recall from a SOINN cluster's mean,
// and a key group of the commands flown before (the last one, or their running mean) — what
// lets the memory hold a steady force's trim, as a PID's integral does. Not thread-safe.
#pragma once

#include <array>
#include <span>
#include <string>

#include "policy/soiam/memory_file.hpp"

namespace quadcrl::policy::soiam {

inline constexpr int kWindow = 3;  // ω

struct PoolConfig {
  SoinnConfig soinn;
  double fine_radius_m = 0.3;                     // the manager's switch
  double fine_command = 0.34;                     // the fine sets' command range
  double position_scale_m = 0.5;                  // key group scale: positions
  double step_scale_m = 0.025;                    // … and the steps between successive positions (0.5 m/s at 20 Hz)
  double command_scale = 0.2;                     // value group scale
  PoolOptions options = PoolOptions::improved();  // of a new memory; a loaded one keeps its own
  void validate() const;
};

// One time step: the position relative to the target (position − target, m; z is the
// altitude above the target altitude) and the pilot's AR.Drone command.
struct Sample {
  float ex = 0, ey = 0, ez = 0;
  float roll = 0, pitch = 0, vertical = 0;
  // The running mean of the commands flown before this step (fill_command_means), which a
  // pool with CommandKey::kMean keys on.
  float mean_roll = 0, mean_pitch = 0, mean_vertical = 0;
};
inline constexpr int kCommandMeanSteps = 40;  // the running mean's horizon: 2 s at 20 Hz
// Fills each sample's mean_* from the commands before it (exponentially over
// kCommandMeanSteps steps), continuing from `before` — the sample preceding the span — or
// from rest (0) without one.
void fill_command_means(std::span<Sample> samples, const Sample* before = nullptr);
using Window = std::array<Sample, kWindow>;  // oldest first

struct Recalled {
  float roll = 0, pitch = 0, vertical = 0;
  bool fine_xy = false, fine_z = false;  // which set answered (an axis with nothing learned answers 0)
};

enum class Set { kCoarse, kFine };
// XY and Z demonstrations are collected and learned separately (thesis §3.4.1 step 3).
enum class Planes { kXy, kZ, kBoth };
const char* planes_name(Planes planes);        // "xy" | "z" | "both"
Planes parse_planes(const std::string& name);  // throws std::invalid_argument

struct DemonstrationLearned {
  int windows = 0;  // learned into the coarse set
  int fine = 0;     // of them, also into a fine set
};

class DataPool {
 public:
  explicit DataPool(const PoolConfig& config);
  // From a memory file's six memories ("x", "y", "z", "x_fine", "y_fine", "z_fine") and the
  // options they were learned with (which replace config.options).
  DataPool(const PoolConfig& config, SavedPool saved);

  // Learns one window into the coarse set, or into the fine set (only windows whose every
  // command is within the fine range are accepted there; returns whether it was learned).
  bool learn(const Window& window, Set set = Set::kCoarse, Planes planes = Planes::kBoth);
  // Learns every window of a demonstration (successive samples of one flight) into the
  // coarse set — with the teacher's delay undone, each command paired with the positions
  // teacher_delay_steps before it (the last d samples' positions answer nothing yet) — and into each plane's fine set those whose
  // newest position error in that plane is within the fine radius and whose commands are all within the fine range.
  DemonstrationLearned learn_demonstration(std::span<const Sample> samples, Planes planes);
  // The command for the current window; false while no coarse memory holds anything.
  bool recall(const Window& window, Recalled& out) const;

  // The teacher's reaction delay as estimated from a demonstration; applies to this and later
  // lessons (on-line learning), and is saved with the memory. Throws std::invalid_argument.
  void set_teacher_delay(int steps);

  const NamedMemories& memories() const { return memories_; }
  const PoolConfig& config() const { return config_; }
  const PoolOptions& options() const { return config_.options; }

 private:
  bool within_fine_commands(const Window& window) const;
  DemonstrationLearned learn_windows(std::span<const Sample> samples, Planes planes);
  AssociativeMemory& memory(int index) { return memories_[index].second; }
  const AssociativeMemory& memory(int index) const { return memories_[index].second; }

  PoolConfig config_;
  NamedMemories memories_;  // x, y, z, x_fine, y_fine, z_fine
};

}  // namespace quadcrl::policy::soiam
