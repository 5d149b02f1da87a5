#include "policy/soiam/data_pool.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace quadcrl::policy::soiam {

namespace {

constexpr int kAxes = 3;  // x, y, z
constexpr const char* kNames[2 * kAxes] = {"x", "y", "z", "x_fine", "y_fine", "z_fine"};
constexpr int kFine = kAxes;  // memory index: axis, + kFine for the fine set

constexpr int kMaxKey = kWindow + 1;  // positions and steps, and the last command

int key_size(const PoolOptions& o) { return kWindow + (o.command_key != CommandKey::kNone ? 1 : 0); }

NamedMemories fresh_memories(const PoolConfig& c) {
  NamedMemories m;
  for (const char* name : kNames)
    m.emplace_back(name, AssociativeMemory({key_size(c.options), kWindow, c.position_scale_m, c.command_scale}, c.soinn));
  return m;
}

float position(const Sample& s, int axis) { return axis == 0 ? s.ex : axis == 1 ? s.ey : s.ez; }
// The command that moves the quadcopter along the axis: pitch (< 0 flies towards +x), roll, vertical speed.
float command(const Sample& s, int axis) { return axis == 0 ? s.pitch : axis == 1 ? s.roll : s.vertical; }
float mean_command(const Sample& s, int axis) { return axis == 0 ? s.mean_pitch : axis == 1 ? s.mean_roll : s.mean_vertical; }
float& command(Recalled& r, int axis) { return axis == 0 ? r.pitch : axis == 1 ? r.roll : r.vertical; }

bool in_plane(int axis, Planes planes) { return planes == Planes::kBoth || (axis == 2) == (planes == Planes::kZ); }

// The key is the newest position and the two steps between the window's positions: the
// same information, but the steps — a speed — get their own scale (§3.3.1 groups by unit),
// so that nodes tell a quadcopter moving towards the target from one moving away.
// AssociativeMemory divides the whole key by the position scale, so the steps are
// pre-multiplied to end up divided by the step scale. The command group (when the options
// have one) is the command flown a step before the newest, or the running mean of those
// before: with it the same positions can ask for a trim in a wind and none without.
struct KeyWeights {
  double step = 1, command = 1;
  CommandKey command_key = CommandKey::kNone;
};

KeyWeights weights_of(const PoolConfig& c) {
  return {c.position_scale_m / c.step_scale_m, c.position_scale_m / c.options.command_key_scale, c.options.command_key};
}

void axis_pair(const Window& w, int axis, const KeyWeights& k, float key[kMaxKey], float value[kWindow]) {
  key[0] = position(w[kWindow - 1], axis);
  for (int t = 1; t < kWindow; ++t) key[t] = static_cast<float>(k.step * (position(w[t], axis) - position(w[t - 1], axis)));
  if (k.command_key == CommandKey::kLast) key[kWindow] = static_cast<float>(k.command * command(w[kWindow - 2], axis));
  if (k.command_key == CommandKey::kMean) key[kWindow] = static_cast<float>(k.command * mean_command(w[kWindow - 1], axis));
  for (int t = 0; t < kWindow; ++t) value[t] = command(w[t], axis);
}

// The demonstration with each sample's command replaced by the one `delay` steps later: the
// command that answered these positions.
std::vector<Sample> commands_paired_with_what_they_answered(std::span<const Sample> samples, int delay) {
  std::vector<Sample> paired;
  if (samples.size() <= static_cast<std::size_t>(delay)) return paired;
  paired.assign(samples.begin(), samples.end() - delay);
  for (std::size_t i = 0; i < paired.size(); ++i) {
    paired[i].roll = samples[i + delay].roll;
    paired[i].pitch = samples[i + delay].pitch;
    paired[i].vertical = samples[i + delay].vertical;
  }
  return paired;
}

}  // namespace

void fill_command_means(std::span<Sample> samples, const Sample* before) {
  constexpr float kRate = 1.0f / kCommandMeanSteps;
  Sample previous = before ? *before : Sample{};  // from rest: no command, no mean
  for (Sample& s : samples) {
    s.mean_roll = previous.mean_roll + kRate * (previous.roll - previous.mean_roll);
    s.mean_pitch = previous.mean_pitch + kRate * (previous.pitch - previous.mean_pitch);
    s.mean_vertical = previous.mean_vertical + kRate * (previous.vertical - previous.mean_vertical);
    previous = s;
  }
}

const char* planes_name(Planes planes) { return planes == Planes::kXy ? "xy" : planes == Planes::kZ ? "z" : "both"; }

Planes parse_planes(const std::string& name) {
  for (Planes p : {Planes::kXy, Planes::kZ, Planes::kBoth})
    if (name == planes_name(p)) return p;
  throw std::invalid_argument("unknown plane '" + name + "' (expected xy, z or both)");
}

void PoolConfig::validate() const {
  soinn.validate();
  if (!(fine_radius_m > 0 && fine_radius_m < 100)) throw std::invalid_argument("data pool: fine radius must be in (0, 100) m");
  if (!(step_scale_m > 0 && step_scale_m < 100)) throw std::invalid_argument("data pool: step scale must be in (0, 100) m");
  if (!(fine_command > 0 && fine_command <= 1)) throw std::invalid_argument("data pool: fine command range must be in (0, 1]");
  options.validate();
}

DataPool::DataPool(const PoolConfig& config) : config_((config.validate(), config)), memories_(fresh_memories(config)) {}

DataPool::DataPool(const PoolConfig& config, SavedPool saved) : config_((config.validate(), config)) {
  config_.options = saved.options;
  config_.validate();
  NamedMemories& memories = saved.memories;
  const NamedMemories expected = fresh_memories(config_);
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
  float key[kMaxKey], value[kWindow];
  for (int axis = 0; axis < kAxes; ++axis) {
    if (!in_plane(axis, planes)) continue;
    axis_pair(w, axis, weights_of(config_), key, value);
    memory(axis + (set == Set::kFine ? kFine : 0)).learn({key, static_cast<std::size_t>(key_size(config_.options))}, value);
  }
  return true;
}

void DataPool::set_teacher_delay(int steps) {
  PoolOptions o = config_.options;
  o.teacher_delay_steps = steps;
  o.validate();
  config_.options = o;
}

DemonstrationLearned DataPool::learn_demonstration(std::span<const Sample> samples, Planes planes) {
  const PoolOptions& o = config_.options;
  if (!o.undo_teacher_delay || o.teacher_delay_steps == 0) return learn_windows(samples, planes);
  return learn_windows(commands_paired_with_what_they_answered(samples, o.teacher_delay_steps), planes);
}

DemonstrationLearned DataPool::learn_windows(std::span<const Sample> samples, Planes planes) {
  DemonstrationLearned learned;
  for (std::size_t end = kWindow; end <= samples.size(); ++end) {
    Window w;
    std::copy(samples.begin() + static_cast<std::ptrdiff_t>(end - kWindow), samples.begin() + static_cast<std::ptrdiff_t>(end),
              w.begin());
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
  float key[kMaxKey], value[kWindow], unused[kWindow];
  const PoolOptions& o = config_.options;
  const std::span<const float> whole_key{key, static_cast<std::size_t>(key_size(o))};
  for (int axis = 0; axis < kAxes; ++axis) {
    const bool fine = axis == 2 ? out.fine_z : out.fine_xy;
    axis_pair(w, axis, weights_of(config_), key, unused);
    const AssociativeMemory& m = memory(axis + (fine ? kFine : 0));
    const bool known =
        o.recall == RecallMethod::kCluster ? m.recall_cluster(whole_key, value) : m.recall(whole_key, value, o.neighbours);
    command(out, axis) = known ? value[kWindow - 1] : 0.0f;  // the newest command of the window
  }
  return true;
}

}  // namespace quadcrl::policy::soiam
