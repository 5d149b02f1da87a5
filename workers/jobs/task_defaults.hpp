// Per-task defaults: a task may override the global default of any job field. The table
// (task_defaults.cpp) holds one row per task, fields in their JSON form. A row applies only to
// the fields the user did not give — neither as an option of `train`/`submit` nor in a submit
// request's JSON — so an explicit value always wins. docs/usage.md's "Hyperparameters" lists them.
#pragma once

#include <map>
#include <set>
#include <string>

#include <nlohmann/json.hpp>

namespace quadcrl::workers {

struct JobSpec;

using TaskDefaults = std::map<std::string, nlohmann::json>;  // task → {field: default}

const TaskDefaults& task_defaults();

// Sets the fields of the row of spec.env.task that `given` does not name. Throws FieldError
// naming the field if a row's value is out of range or names no field.
void apply_task_defaults(JobSpec& spec, const std::set<std::string>& given, const TaskDefaults& table = task_defaults());

// For --help: what the table overrides, or that it overrides nothing.
std::string describe_task_defaults(const TaskDefaults& table = task_defaults());

}  // namespace quadcrl::workers
