// SOIAM: an associative memory learned by SOINN (thesis §3.3). Each training item is the
// pair [key; value] — a key of ω successive posture states and the matching window of
// commands (thesis Eq. 3.3) — learned as one SOINN input. Key and value have different units,
// so each group is divided by its own scale before the two are joined (§3.3.1). Recall finds
// the node nearest to a key on the key part only and returns that node's value part; with
// k > 1 the inverse-distance weighted mean of the k nearest nodes' values.
// recall() does not allocate. Not thread-safe.
#pragma once

#include <span>
#include <vector>

#include "policy/soiam/soinn.hpp"

namespace quadcrl::policy::soiam {

struct MemoryShape {
  int key_size = 0;                           // ω × state dimensions
  int value_size = 0;                         // ω × command dimensions
  double key_scale = 1.0, value_scale = 1.0;  // each group is divided by its scale
  void validate() const;
  bool operator==(const MemoryShape&) const = default;
};

class AssociativeMemory {
 public:
  AssociativeMemory(const MemoryShape& shape, const SoinnConfig& config);

  void learn(std::span<const float> key, std::span<const float> value);
  // The remembered value for `key` (unscaled) into `value`; false while the memory is empty.
  bool recall(std::span<const float> key, std::span<float> value, int k = 1) const;
  // The win-weighted mean value of the nearest node's cluster (its connected component, at
  // most kMaxClusterRecall nodes breadth-first from it); false while the memory is empty.
  bool recall_cluster(std::span<const float> key, std::span<float> value) const;
  static constexpr int kMaxClusterRecall = 64;

  const MemoryShape& shape() const { return shape_; }
  const Soinn& network() const { return net_; }
  Soinn& network() { return net_; }

 private:
  void scale_into(std::span<const float> key, std::span<const float> value) const;

  MemoryShape shape_;
  Soinn net_;
  mutable std::vector<float> item_;  // scratch: the scaled [key; value]
  mutable std::vector<int> nearest_;
  mutable std::vector<float> nearest_distance_;
};

}  // namespace quadcrl::policy::soiam
