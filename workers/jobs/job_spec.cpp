#include "workers/jobs/job_spec.hpp"

#include <set>

#include "workers/jobs/command_options.hpp"
#include "workers/jobs/spec_fields.hpp"

namespace quadcrl::workers {

namespace {

// The names of the fields given on a parsed command line (their options' counts).
class GivenOptions {
 public:
  explicit GivenOptions(const CLI::App& command) : command_(command) {}
  template <class T>
  void integer(const char* name, T&, T, T, const char*) {
    note(name);
  }
  void number(const char* name, double&, double, double, const char*) { note(name); }
  void numbers(const char* name, std::vector<double>&, int, double, double, const char*) { note(name); }
  void choice(const char* name, std::string&, const std::vector<std::string>&, const char*) { note(name); }
  void path(const char* name, std::string&, const char*) { note(name); }
  void hosts(const char* name, std::vector<std::string>&, const char*) { note(name); }
  std::set<std::string> names;

 private:
  void note(const char* name) {
    if (command_.count(option_name(name)) > 0) names.insert(name);
  }
  const CLI::App& command_;
};

// The workers a host entry names ("a:2" → 2), or 0.
int workers_named(const std::string& entry) {
  const std::size_t colon = entry.find(':');
  return colon == std::string::npos ? 0 : std::stoi(entry.substr(colon + 1));
}

}  // namespace

void check_hosts_fit(JobSpec& spec) {
  if (spec.hosts.empty() && spec.hostfile.empty()) return;
  if (!spec.hosts.empty() && !spec.hostfile.empty()) throw FieldError("hostfile", "give hosts or hostfile, not both");
  if (spec.mode == "serial")
    throw FieldError(spec.hosts.empty() ? "hostfile" : "hosts", "a job on several hosts needs mode sync or async");
  int named = 0;
  for (const std::string& entry : spec.hosts) {
    const int n = workers_named(entry);
    if (n != 0 && named != 0 && n != named)
      throw FieldError("hosts", "every host runs the same number of workers (the ranks of one job must agree): '" + entry +
                                    "' names " + std::to_string(n) + ", another " + std::to_string(named));
    if (n != 0) named = n;
  }
  if (named != 0) spec.workers = named;
}

void add_job_options(CLI::App& command, JobSpec& spec, const TaskDefaults& defaults) {
  CliFields fields(command);
  visit_job_fields(spec, fields);
  command.footer(describe_task_defaults(defaults));
  // Before the command's own callback: the task's defaults fill what was not given.
  command.parse_complete_callback([&command, &spec, &defaults] {
    GivenOptions given(command);
    visit_job_fields(spec, given);
    apply_task_defaults(spec, given.names, defaults);
    check_hosts_fit(spec);
  });
}

nlohmann::json to_json(const JobSpec& spec) {
  nlohmann::json out = nlohmann::json::object();
  JsonWriter writer(out);
  visit_job_fields(spec, writer);
  return out;
}

JobSpec job_spec_from_json(const nlohmann::json& json, const TaskDefaults& defaults) {
  JobSpec spec;
  JsonReader reader(json);
  visit_job_fields(spec, reader);
  reader.finish();
  std::set<std::string> given;
  for (const auto& [field, value] : json.items()) given.insert(field);
  apply_task_defaults(spec, given, defaults);
  check_hosts_fit(spec);
  return spec;
}

}  // namespace quadcrl::workers
