#include "policy/soiam/data_pool.hpp"

#include <cmath>
#include <stdexcept>

namespace quadcrl::policy::soiam {

namespace {

constexpr const char* kNames[4] = {"xy", "z", "xy_fine", "z_fine"};
constexpr int kXy = 0, kZ = 1, kFine = 2;  // memory index: plane + kFine for the fine set

NamedMemories fresh_memories(const PoolConfig& c) {
  NamedMemories m;
  for (int k = 0; k < 4; ++k) {
    const bool xy = k % 2 == kXy;
    const MemoryShape shape{kWindow * (xy ? 2 : 1), kWindow * (xy ? 2 : 1), c.position_scale_m, c.command_scale};
    m.emplace_back(kNames[k], AssociativeMemory(shape, c.soinn));
  }
  return m;
}

void xy_pair(const Window& w, float key[2 * kWindow], float value[2 * kWindow]) {
  for (int t = 0; t < kWindow; ++t) {
    key[2 * t] = w[t].ex;
    key[2 * t + 1] = w[t].ey;
    value[2 * t] = w[t].roll;
    value[2 * t + 1] = w[t].pitch;
  }
}

void z_pair(const Window& w, float key[kWindow], float value[kWindow]) {
  for (int t = 0; t < kWindow; ++t) {
    key[t] = w[t].ez;
    value[t] = w[t].vertical;
  }
}

}  // namespace

void PoolConfig::validate() const {
  soinn.validate();
  if (!(fine_radius_m > 0 && fine_radius_m < 100)) throw std::invalid_argument("data pool: fine radius must be in (0, 100) m");
  if (!(fine_command > 0 && fine_command <= 1)) throw std::invalid_argument("data pool: fine command range must be in (0, 1]");
}

DataPool::DataPool(const PoolConfig& config) : config_((config.validate(), config)), memories_(fresh_memories(config)) {}

DataPool::DataPool(const PoolConfig& config, NamedMemories memories) : config_((config.validate(), config)) {
  const NamedMemories expected = fresh_memories(config);
  if (memories.size() != 4) throw std::invalid_argument("data pool: a memory file must hold xy, z, xy_fine and z_fine");
  for (int k = 0; k < 4; ++k)
    if (memories[k].first != kNames[k] || !(memories[k].second.shape() == expected[k].second.shape()))
      throw std::invalid_argument(std::string("data pool: memory ") + kNames[k] + " is missing or of another shape");
  memories_ = std::move(memories);
}

bool DataPool::learn(const Window& w, Set set) {
  if (set == Set::kFine) {
    const float limit = static_cast<float>(config_.fine_command);
    for (const Sample& s : w)
      if (std::abs(s.roll) > limit || std::abs(s.pitch) > limit || std::abs(s.vertical) > limit) return false;
  }
  const int fine = set == Set::kFine ? kFine : 0;
  float key[2 * kWindow], value[2 * kWindow];
  xy_pair(w, key, value);
  memory(kXy + fine).learn({key, 2 * kWindow}, {value, 2 * kWindow});
  z_pair(w, key, value);
  memory(kZ + fine).learn({key, kWindow}, {value, kWindow});
  return true;
}

bool DataPool::recall(const Window& w, Recalled& out) const {
  const Sample& now = w[kWindow - 1];
  out.fine_xy = std::hypot(now.ex, now.ey) < config_.fine_radius_m && memory(kXy + kFine).network().size() > 0;
  out.fine_z = std::abs(now.ez) < config_.fine_radius_m && memory(kZ + kFine).network().size() > 0;
  float key[2 * kWindow], value[2 * kWindow], unused[2 * kWindow];
  xy_pair(w, key, unused);
  if (!memory(kXy + (out.fine_xy ? kFine : 0)).recall({key, 2 * kWindow}, {value, 2 * kWindow})) return false;
  out.roll = value[2 * kWindow - 2];  // the newest command of the window
  out.pitch = value[2 * kWindow - 1];
  z_pair(w, key, unused);
  if (!memory(kZ + (out.fine_z ? kFine : 0)).recall({key, kWindow}, {value, kWindow})) return false;
  out.vertical = value[kWindow - 1];
  return true;
}

}  // namespace quadcrl::policy::soiam
