#include "policy/trpo/reducer.hpp"

#include <algorithm>

namespace quadcrl::policy {

double Reducer::mean(std::span<double> values, double weight) {
  scratch_.resize(values.size() + 1);
  for (std::size_t k = 0; k < values.size(); ++k) scratch_[k] = weight * values[k];
  scratch_.back() = weight;
  sum(scratch_);
  const double total = scratch_.back();
  for (std::size_t k = 0; k < values.size(); ++k) values[k] = total > 0 ? scratch_[k] / total : 0.0;
  return total;
}

double weighted_mean(Reducer* reducer, std::span<double> values, double weight) {
  return reducer ? reducer->mean(values, weight) : weight;
}

}  // namespace quadcrl::policy
