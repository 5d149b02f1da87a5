// The flight the dashboard shows: a job's best policy (best.qcrl, which evaluations keep, else
// its latest checkpoint.qcrl) flown through one episode of the job's task and environment, as
// `quadcrl eval --job` flies it (workers::evaluate_flights, mean actions).
#pragma once

#include <cstdint>

#include <nlohmann/json.hpp>

namespace quadcrl::daemon {

// `job`: the record quadcrld's `status` returns for one job (its dir, checkpoint and spec).
// Returns {checkpoint, task, seed, metrics (as `fly --json`), time_s, x_m, y_m, target_x_m,
// target_y_m} with at most kMaxFlightPoints samples. Files are read as the calling user.
// Throws std::invalid_argument for a task that is not a quadcopter's or a job without a
// checkpoint yet, std::runtime_error when the checkpoint cannot be read.
nlohmann::json fly_best_policy(const nlohmann::json& job, std::uint64_t seed);

inline constexpr std::size_t kMaxFlightPoints = 4000;

}  // namespace quadcrl::daemon
