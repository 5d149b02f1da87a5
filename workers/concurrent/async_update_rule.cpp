#include "workers/concurrent/async_update_rule.hpp"

#include <stdexcept>

namespace quadcrl::workers {

AsyncUpdate parse_async_update(const std::string& name) {
  if (name == "scaled") return AsyncUpdate::kScaled;
  if (name == "split_kl") return AsyncUpdate::kSplitKl;
  if (name == "unscaled") return AsyncUpdate::kUnscaled;
  throw std::invalid_argument("async_update must be scaled, split_kl or unscaled, not '" + name + "'");
}

std::string async_update_name(AsyncUpdate update) {
  switch (update) {
    case AsyncUpdate::kScaled:
      return "scaled";
    case AsyncUpdate::kSplitKl:
      return "split_kl";
    case AsyncUpdate::kUnscaled:
      return "unscaled";
  }
  return "?";
}

}  // namespace quadcrl::workers
