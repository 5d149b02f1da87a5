// The rule by which an asynchronous worker's update enters the shared θ and φ, as a job names
// it (job fields async_update and async_max_staleness); what each rule does is in
// workers/concurrent/async_update.hpp, which applies it.
#pragma once

#include <string>

namespace quadcrl::workers {

enum class AsyncUpdate { kScaled, kSplitKl, kUnscaled };

AsyncUpdate parse_async_update(const std::string& name);  // throws std::invalid_argument
std::string async_update_name(AsyncUpdate update);

struct AsyncUpdateRule {
  AsyncUpdate update = AsyncUpdate::kScaled;
  int max_staleness = 0;  // refuse changes computed from θ more than this many versions old; 0: never
};

}  // namespace quadcrl::workers
