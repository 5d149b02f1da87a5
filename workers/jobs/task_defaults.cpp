#include "workers/jobs/task_defaults.hpp"

#include "workers/jobs/job_spec.hpp"
#include "workers/jobs/spec_fields.hpp"

namespace quadcrl::workers {

const TaskDefaults& task_defaults() {
  // One row per task, e.g. {"mujoco:reacher", {{"batch_steps", 15000}, {"gamma", 0.99}}}. Empty:
  // every default is global today (the MuJoCo tasks' episode lengths are the tasks' own, through
  // episode_steps = 0).
  static const TaskDefaults table = {};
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
  std::string text = "Defaults are global; a task may override some where the option is not given (README: Hyperparameters).";
  if (table.empty()) return text + " No task overrides any today.";
  for (const auto& [task, row] : table) {
    text += "\n  " + task + ":";
    for (const auto& [field, value] : row.items()) text.append(" ").append(option_name(field)).append(" ").append(value.dump());
  }
  return text;
}

}  // namespace quadcrl::workers
