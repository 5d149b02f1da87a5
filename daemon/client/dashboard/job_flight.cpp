#include "daemon/client/dashboard/job_flight.hpp"

#include <filesystem>
#include <stdexcept>
#include <string>

#include "daemon/client/fly_command.hpp"
#include "policy/checkpoint.hpp"
#include "workers/evaluation/evaluation.hpp"
#include "workers/jobs/job_spec.hpp"

namespace quadcrl::daemon {

namespace {

std::filesystem::path best_checkpoint(const nlohmann::json& job) {
  const std::filesystem::path best = std::filesystem::path(job.at("dir").get<std::string>()) / "best.qcrl";
  if (std::filesystem::exists(best)) return best;
  const std::filesystem::path latest = job.at("checkpoint").get<std::string>();
  if (!std::filesystem::exists(latest)) throw std::invalid_argument(job.value("job", "the job") + " has no checkpoint yet");
  return latest;
}

nlohmann::json trajectory_json(const sim::Flight& flight) {
  nlohmann::json t{{"time_s", nlohmann::json::array()},
                   {"x_m", nlohmann::json::array()},
                   {"y_m", nlohmann::json::array()},
                   {"target_x_m", nlohmann::json::array()},
                   {"target_y_m", nlohmann::json::array()}};
  const std::size_t stride = flight.samples.size() / kMaxFlightPoints + 1;
  for (std::size_t i = 0; i < flight.samples.size(); i += stride) {
    const sim::TrajectorySample& s = flight.samples[i];
    t["time_s"].push_back(s.time_s);
    t["x_m"].push_back(s.x_m);
    t["y_m"].push_back(s.y_m);
    t["target_x_m"].push_back(s.target_x_m);
    t["target_y_m"].push_back(s.target_y_m);
  }
  return t;
}

}  // namespace

nlohmann::json fly_best_policy(const nlohmann::json& job, std::uint64_t seed) {
  const workers::JobSpec spec = workers::job_spec_from_json(job.at("spec"));
  if (!sim::is_quad_task(spec.env.task))
    throw std::invalid_argument("task " + spec.env.task + " is not a quadcopter's: nothing to fly");
  const std::filesystem::path checkpoint = best_checkpoint(job);
  const auto flights =
      workers::evaluate_flights(policy::load_checkpoint(checkpoint), spec.env.task, spec.env.to_env_options(), 1, seed);
  nlohmann::json out = trajectory_json(flights.front());
  out["checkpoint"] = checkpoint.string();
  out["task"] = spec.env.task;
  out["seed"] = seed;
  out["metrics"] = metrics_json(flights.front().metrics);
  return out;
}

}  // namespace quadcrl::daemon
