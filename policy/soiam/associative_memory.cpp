#include "policy/soiam/associative_memory.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

namespace quadcrl::policy::soiam {

void MemoryShape::validate() const {
  if (key_size < 1 || value_size < 1 || key_size + value_size > 4096)
    throw std::invalid_argument("soiam: key and value sizes must be >= 1 and together <= 4096");
  if (!(key_scale > 0 && std::isfinite(key_scale) && value_scale > 0 && std::isfinite(value_scale)))
    throw std::invalid_argument("soiam: scales must be positive and finite");
}

AssociativeMemory::AssociativeMemory(const MemoryShape& shape, const SoinnConfig& config)
    : shape_((shape.validate(), shape)),
      net_(shape.key_size + shape.value_size, config),
      item_(static_cast<std::size_t>(shape.key_size + shape.value_size)) {
  nearest_.reserve(kMaxClusterRecall);  // recall(k ≤ 64) and recall_cluster never allocate
  nearest_distance_.reserve(64);
}

void AssociativeMemory::scale_into(std::span<const float> key, std::span<const float> value) const {
  if (static_cast<int>(key.size()) != shape_.key_size)
    throw std::invalid_argument("soiam: a key has " + std::to_string(key.size()) + " values, not " +
                                std::to_string(shape_.key_size));
  for (int i = 0; i < shape_.key_size; ++i) {
    if (!std::isfinite(key[i])) throw std::invalid_argument("soiam: key value " + std::to_string(i) + " is not finite");
    item_[i] = static_cast<float>(key[i] / shape_.key_scale);
  }
  for (std::size_t i = 0; i < value.size(); ++i) {
    if (!std::isfinite(value[i])) throw std::invalid_argument("soiam: value " + std::to_string(i) + " is not finite");
    item_[shape_.key_size + i] = static_cast<float>(value[i] / shape_.value_scale);
  }
}

void AssociativeMemory::learn(std::span<const float> key, std::span<const float> value) {
  if (static_cast<int>(value.size()) != shape_.value_size)
    throw std::invalid_argument("soiam: a value has " + std::to_string(value.size()) + " values, not " +
                                std::to_string(shape_.value_size));
  scale_into(key, value);
  net_.learn(item_);
}

bool AssociativeMemory::recall(std::span<const float> key, std::span<float> value, int k) const {
  if (static_cast<int>(value.size()) != shape_.value_size)
    throw std::invalid_argument("soiam: the value buffer has the wrong size");
  if (k < 1 || k > 64) throw std::invalid_argument("soiam: k must be in [1, 64]");
  scale_into(key, {});
  if (net_.size() == 0) return false;
  if (k == 1) {
    const int node = net_.nearest(item_, 0, shape_.key_size).first;
    for (int i = 0; i < shape_.value_size; ++i)
      value[i] = static_cast<float>(net_.weight(node, shape_.key_size + i) * shape_.value_scale);
    return true;
  }
  net_.nearest_k(item_, 0, shape_.key_size, k, nearest_, nearest_distance_);
  double total = 0;
  for (float& v : value) v = 0;
  for (std::size_t j = 0; j < nearest_.size(); ++j) {
    const double w = 1.0 / (std::sqrt(static_cast<double>(nearest_distance_[j])) + 1e-9);
    total += w;
    for (int i = 0; i < shape_.value_size; ++i) value[i] += static_cast<float>(w * net_.weight(nearest_[j], shape_.key_size + i));
  }
  for (float& v : value) v = static_cast<float>(v / total * shape_.value_scale);
  return true;
}

bool AssociativeMemory::recall_cluster(std::span<const float> key, std::span<float> value) const {
  if (static_cast<int>(value.size()) != shape_.value_size)
    throw std::invalid_argument("soiam: the value buffer has the wrong size");
  scale_into(key, {});
  if (net_.size() == 0) return false;
  nearest_.assign(1, net_.nearest(item_, 0, shape_.key_size).first);
  // Breadth-first over the winner's edges; nearest_ is both the queue and the visited set.
  for (std::size_t next = 0; next < nearest_.size(); ++next)
    for (const Edge& e : net_.neighbours(nearest_[next]))
      if (nearest_.size() < kMaxClusterRecall && std::find(nearest_.begin(), nearest_.end(), e.node) == nearest_.end())
        nearest_.push_back(e.node);
  double total = 0;
  for (float& v : value) v = 0;
  for (const int node : nearest_) {
    total += net_.wins(node);
    for (int i = 0; i < shape_.value_size; ++i)
      value[i] += static_cast<float>(net_.wins(node) * net_.weight(node, shape_.key_size + i));
  }
  for (float& v : value) v = static_cast<float>(v / total * shape_.value_scale);
  return true;
}

}  // namespace quadcrl::policy::soiam
