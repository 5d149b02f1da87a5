#include "workers/jobs/job_spec.hpp"

#include "workers/jobs/spec_fields.hpp"

namespace quadcrl::workers {

void add_job_options(CLI::App& command, JobSpec& spec) {
  CliFields fields(command);
  visit_job_fields(spec, fields);
}

nlohmann::json to_json(const JobSpec& spec) {
  nlohmann::json out = nlohmann::json::object();
  JsonWriter writer(out);
  visit_job_fields(spec, writer);
  return out;
}

JobSpec job_spec_from_json(const nlohmann::json& json) {
  JobSpec spec;
  JsonReader reader(json);
  visit_job_fields(spec, reader);
  reader.finish();
  return spec;
}

}  // namespace quadcrl::workers
