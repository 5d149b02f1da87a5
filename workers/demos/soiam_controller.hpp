// Flight by recall (thesis §3.3, Fig. 3.2): each control step the last ω = 3 positions
// relative to the target form the key, and the SOIAM data pool answers with the AR.Drone
// command [roll, pitch, vertical speed]; the heading is held by a fixed yaw-rate law (the
// memory does not learn yaw). Flies the drone command interface (TaskConfig::command =
// kDrone, 11-value observation).
//
// With a teacher (`--learn-online`, the interruptive hovering of §3.5.1): a pilot watches
// the flight and takes over whenever the position error leaves `takeover_m`, handing back
// once it is within `release_m`; what it flies is learned into the memory as it happens, so
// the memory adapts to a new environment (wind) while flying.
//
// A jump of the position by more than 0.25 m in one control period is a target that moved
// (a waypoint), not a flight: the window starts again from the new position.
//
// Every sample of the window carries the commands flown and their running mean
// (policy::soiam::fill_command_means), so that a pool with a command key can recall, and
// learn from lessons, a trim it has flown. A pool that undoes the teacher's delay d pairs a
// lesson's commands with the positions d samples before them: the last d samples of each
// lesson (of `batch`) answer nothing yet and are not learned.
//
// The memory is behind SoiamMemory: a local DataPool, or soiamd over its socket (whose
// calls throw DaemonRefusal or std::runtime_error when soiamd refuses or is gone). One
// instance per flight; not thread-safe.
#pragma once

#include <memory>
#include <vector>

#include "policy/soiam/data_pool.hpp"
#include "sim/controller.hpp"

namespace quadcrl::workers {

// Where a SOIAM flight recalls from and learns into. Not thread-safe.
class SoiamMemory {
 public:
  virtual ~SoiamMemory() = default;
  // False while the memory holds nothing to recall.
  virtual bool recall(const policy::soiam::Window& window, policy::soiam::Recalled& out) = 0;
  virtual void learn(std::span<const policy::soiam::Sample> samples, policy::soiam::Planes planes) = 0;
};

// A data pool in this process.
class LocalSoiamMemory final : public SoiamMemory {
 public:
  explicit LocalSoiamMemory(policy::soiam::DataPool& pool) : pool_(pool) {}
  bool recall(const policy::soiam::Window& window, policy::soiam::Recalled& out) override { return pool_.recall(window, out); }
  void learn(std::span<const policy::soiam::Sample> samples, policy::soiam::Planes planes) override {
    pool_.learn_demonstration(samples, planes);
  }

 private:
  policy::soiam::DataPool& pool_;
};

struct OnlineLearning {
  double takeover_m = 0.25;  // the teacher takes over beyond this position error (m, xy or z)
  double release_m = 0.1;    // … and hands back within this one
  int batch = 20;            // samples per learn request while the teacher flies
};

struct SoiamFlightStats {
  std::int64_t steps = 0;
  std::int64_t teacher_steps = 0;  // steps the teacher flew
  std::int64_t takeovers = 0;
  std::int64_t recall_misses = 0;  // steps with an empty memory (zero command sent)
};

class SoiamController final : public sim::Controller {
 public:
  // `teacher` may be null (recall only). The memory must outlive the controller.
  SoiamController(SoiamMemory& memory, std::unique_ptr<sim::Controller> teacher = nullptr, const OnlineLearning& online = {});

  void reset(std::uint64_t seed) override;
  void act(std::span<const double> observation, std::span<double> action) override;
  // Learns what the teacher flew since its last lesson; call it when a flight ends (reset()
  // does it too, for the flight before).
  void finish_flight();
  const SoiamFlightStats& stats() const { return stats_; }

 private:
  void recall_command(std::span<const double> observation, std::span<double> action);
  bool teacher_flies(const policy::soiam::Sample& now);
  void flush_lesson();

  SoiamMemory& memory_;
  std::unique_ptr<sim::Controller> teacher_;
  const OnlineLearning online_;
  policy::soiam::Window window_{};  // the last ω samples, oldest first
  std::int64_t seen_ = 0;
  bool teacher_in_control_ = false;
  std::vector<policy::soiam::Sample> lesson_;  // what the teacher flew, not yet learned
  std::vector<double> teacher_action_ = std::vector<double>(4);
  SoiamFlightStats stats_;
};

}  // namespace quadcrl::workers
