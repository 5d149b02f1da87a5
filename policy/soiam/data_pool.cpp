#include "policy/soiam/data_pool.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace quadcrl::policy::soiam {

namespace {

constexpr int kAxes = 3;  // x, y, z
constexpr const char* kNames[2 * kAxes] = {"x", "y", "z", "x_fine", "y_fine", "z_fine"};
constexpr int kFine = kAxes;  // memory index: axis, + kFine for the fine set

NamedMemories fresh_memories(const PoolConfig& c) {
  NamedMemories m;
  for (const char* name : kNames) m.emplace_back(name, AssociativeMemory({kWindow, kWindow, c.position_scale_m, c.command_scale}, c.soinn));
  return m;
}

float position(const Sample& s, int axis) { return axis == 0 ? s.ex : axis == 1 ? s.ey : s.ez; }
// The command that moves the quadcopter along the axis: pitch (< 0 flies towards +x), roll, vertical speed.
float command(const Sample& s, int axis) { return axis == 0 ? s.pitch : axis == 1 ? s.roll : s.vertical; }
float& command(Recalled& r, int axis) { return axis == 0 ? r.pitch : axis == 1 ? r.roll : r.vertical; }

bool in_plane(int axis, Planes planes) { return planes == Planes::kBoth || (axis == 2) == (planes == Planes::kZ); }

// The key is the newest position and the two steps between the window's positions: the
// same information, but the steps — a speed — get their own scale (§3.3.1 groups by unit),
// so that nodes tell a quadcopter moving towards the target from one moving away.
// AssociativeMemory divides the whole key by the position scale, so the steps are
// pre-multiplied to end up divided by the step scale.
void axis_pair(const Window& w, int axis, double step_weight, float key[kWindow], float value[kWindow]) {
  key[0] = position(w[kWindow - 1], axis);
  for (int t = 1; t < kWindow; ++t) key[t] = static_cast<float>(step_weight * (position(w[t], axis) - position(w[t - 1], axis)));
  for (int t = 0; t < kWindow; ++t) value[t] = command(w[t], axis);
}

}  // namespace

const char* planes_name(Planes planes) { return planes == Planes::kXy ? "xy" : planes == Planes::kZ ? "z" : "both"; }

Planes parse_planes(const std::string& name) {
  for (Planes p : {Planes::kXy, Planes::kZ, Planes::kBoth})
    if (name == planes_name(p)) return p;
  throw std::invalid_argument("unknown plane '" + name + "' (expected xy, z or both)");
}

void PoolConfig::validate() const {
  soinn.validate();
  if (!(fine_radius_m > 0 && fine_radius_m < 100)) throw std::invalid_argument("data pool: fine radius must be in (0, 100) m");
  if (neighbours < 1 || neighbours > 64) throw std::invalid_argument("data pool: neighbours must be in [1, 64]");
  if (!(step_scale_m > 0 && step_scale_m < 100)) throw std::invalid_argument("data pool: step scale must be in (0, 100) m");
  if (!(fine_command > 0 && fine_command <= 1)) throw std::invalid_argument("data pool: fine command range must be in (0, 1]");
}

DataPool::DataPool(const PoolConfig& config) : config_((config.validate(), config)), memories_(fresh_memories(config)) {}

DataPool::DataPool(const PoolConfig& config, NamedMemories memories) : config_((config.validate(), config)) {
  const NamedMemories expected = fresh_memories(config);
  if (memories.size() != expected.size())
    throw std::invalid_argument("data pool: a memory file must hold x, y, z, x_fine, y_fine and z_fine");
  for (std::size_t k = 0; k < expected.size(); ++k)
    if (memories[k].first != kNames[k] || !(memories[k].second.shape() == expected[k].second.shape()))
      throw std::invalid_argument(std::string("data pool: memory ") + kNames[k] + " is missing or of another shape");
  memories_ = std::move(memories);
}

bool DataPool::within_fine_commands(const Window& w) const {
  const float limit = static_cast<float>(config_.fine_command);
  for (const Sample& s : w)
    if (std::abs(s.roll) > limit || std::abs(s.pitch) > limit || std::abs(s.vertical) > limit) return false;
  return true;
}

bool DataPool::learn(const Window& w, Set set, Planes planes) {
  if (set == Set::kFine && !within_fine_commands(w)) return false;
  float key[kWindow], value[kWindow];
  for (int axis = 0; axis < kAxes; ++axis) {
    if (!in_plane(axis, planes)) continue;
    axis_pair(w, axis, step_weight(), key, value);
    memory(axis + (set == Set::kFine ? kFine : 0)).learn(key, value);
  }
  return true;
}

DemonstrationLearned DataPool::learn_demonstration(std::span<const Sample> samples, Planes planes) {
  DemonstrationLearned learned;
  for (std::size_t end = kWindow; end <= samples.size(); ++end) {
    Window w;
    std::copy(samples.begin() + static_cast<std::ptrdiff_t>(end - kWindow), samples.begin() + static_cast<std::ptrdiff_t>(end), w.begin());
    learn(w, Set::kCoarse, planes);
    ++learned.windows;
    // The fine set of each plane takes the windows near the target in that plane.
    const Sample& now = w[kWindow - 1];
    bool fine = false;
    if (planes != Planes::kZ && std::hypot(now.ex, now.ey) < config_.fine_radius_m) fine |= learn(w, Set::kFine, Planes::kXy);
    if (planes != Planes::kXy && std::abs(now.ez) < config_.fine_radius_m) fine |= learn(w, Set::kFine, Planes::kZ);
    learned.fine += fine;
  }
  return learned;
}

bool DataPool::recall(const Window& w, Recalled& out) const {
  const Sample& now = w[kWindow - 1];
  auto has = [&](int index) { return memory(index).network().size() > 0; };
  if (!has(0) && !has(1) && !has(2)) return false;
  out.fine_xy = std::hypot(now.ex, now.ey) < config_.fine_radius_m && has(kFine) && has(kFine + 1);
  out.fine_z = std::abs(now.ez) < config_.fine_radius_m && has(kFine + 2);
  float key[kWindow], value[kWindow], unused[kWindow];
  for (int axis = 0; axis < kAxes; ++axis) {
    const bool fine = axis == 2 ? out.fine_z : out.fine_xy;
    axis_pair(w, axis, step_weight(), key, unused);
    const bool known = memory(axis + (fine ? kFine : 0)).recall(key, value, config_.neighbours);
    command(out, axis) = known ? value[kWindow - 1] : 0.0f;  // the newest command of the window
  }
  return true;
}

}  // namespace quadcrl::policy::soiam
