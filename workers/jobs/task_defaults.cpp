#include "workers/jobs/task_defaults.hpp"

#include "workers/jobs/job_spec.hpp"
#include "workers/jobs/spec_fields.hpp"

namespace quadcrl::workers {

const TaskDefaults& task_defaults() {
  // One row per task. The MuJoCo tasks' episode lengths are the tasks' own (episode_steps = 0).
  static const TaskDefaults table = {
      // trpo_mpi's batch, γ, λ and value targets (the λ-returns): its 50-step episodes are cut
      // by the time limit, and γ = 0.995 looks ≈ 200 steps ahead. −10 in ≈ 98 k env steps
      // instead of ≈ 265 k, −4.5 … −4.7 at 1 M instead of −5.4 (docs/results.md, "Reacher sample
      // efficiency against trpo_mpi"). Its small batches fit the value on all of them: on every
      // 4th window it ends at −4.83 (seeds 1–3).
      {"mujoco:reacher",
       {{"batch_steps", 1024}, {"gamma", 0.99}, {"lambda", 0.98}, {"value_targets", "lambda"}, {"value_subsample", 1}}},
      // The pole tasks' returns span −2,000 (a fall) to 16,000 (40 s up), their discounted
      // returns ±4,000: value targets a freshly initialised network's 20 L-BFGS iterations do
      // not reach. Scaled by 0.01 they do: pole-free, async ×2, MLP, seed 1, went from a best
      // evaluated mean of 2,670 in 830 k env steps to every flight up 40 s at 494 k.
      {"pole", {{"reward_scale", 0.01}}},
      {"pole-free", {{"reward_scale", 0.01}}},
  };
  return table;
}

void apply_task_defaults(JobSpec& spec, const std::set<std::string>& given, const TaskDefaults& table) {
  const auto row = table.find(spec.env.task);
  if (row == table.end()) return;
  nlohmann::json absent = nlohmann::json::object();
  for (const auto& [field, value] : row->second.items())
    if (!given.contains(field)) absent[field] = value;
  JsonReader reader(absent);
  visit_job_fields(spec, reader);
  reader.finish();
}

std::string describe_task_defaults(const TaskDefaults& table) {
  std::string text =
      "Defaults are global; a task may override some where the option is not given (docs/usage.md: Hyperparameters).";
  if (table.empty()) return text + " No task overrides any today.";
  for (const auto& [task, row] : table) {
    text += "\n  " + task + ":";
    for (const auto& [field, value] : row.items()) text.append(" ").append(option_name(field)).append(" ").append(value.dump());
  }
  return text;
}

}  // namespace quadcrl::workers
