#include "daemon/quadcrld/protocol.hpp"

#include <array>

#include "workers/jobs/spec_fields.hpp"

namespace quadcrl::daemon {

namespace {

using workers::FieldError;

constexpr std::array<CommandEntry<Command>, 9> kCommands{{{"submit", Command::kSubmit, {"spec"}},
                                                          {"status", Command::kStatus, {"job"}},
                                                          {"list", Command::kList, {}},
                                                          {"cancel", Command::kCancel, {"job"}},
                                                          {"forget", Command::kForget, {"job"}},
                                                          {"watch", Command::kWatch, {"job"}},
                                                          {"metrics", Command::kMetrics, {"job", "rows", "file"}},
                                                          {"checkpoint", Command::kCheckpoint, {"job"}},
                                                          {"shutdown", Command::kShutdown, {}}}};

bool needs_job(Command c) {
  return c == Command::kCancel || c == Command::kForget || c == Command::kWatch || c == Command::kMetrics ||
         c == Command::kCheckpoint;
}

void read_job(const nlohmann::json& request, Request& r) {
  const auto job = request.find("job");
  if (job == request.end()) {
    if (needs_job(r.command)) throw FieldError("job", "required");
  } else if (!job->is_string() || !is_job_id(job->get<std::string>())) {
    throw FieldError("job", "must be a job id such as \"job-1\"");
  } else {
    r.job = job->get<std::string>();
  }
}

void read_spec(const nlohmann::json& request, Request& r) {
  const auto spec = request.find("spec");
  if (spec == request.end()) throw FieldError("spec", "required");
  if (!spec->is_object()) throw FieldError("spec", "must be a JSON object");
  try {
    r.spec = workers::job_spec_from_json(*spec);
  } catch (const FieldError& e) {
    throw ProtocolError("bad_field", "spec." + printable_field(e.field) + ": " + e.problem);
  }
}

}  // namespace

bool is_job_id(std::string_view id) {
  return id.size() > 4 && id.size() <= 36 && id.substr(0, 4) == "job-" &&
         id.find_first_not_of("abcdefghijklmnopqrstuvwxyz0123456789-") == std::string_view::npos;
}

Request parse_request(std::string_view line) {
  const nlohmann::json request = parse_request_object(line, kMaxLineBytes);
  Request r;
  r.command = parse_command(request, kCommands).command;
  try {
    if (r.command == Command::kSubmit)
      read_spec(request, r);
    else
      read_job(request, r);
    if (r.command == Command::kMetrics) {
      workers::JsonReader fields(request);
      fields.integer("rows", r.rows, 1, 10'000, "");
      fields.choice("file", r.file, {"metrics", "eval"}, "");
    }
  } catch (const FieldError& e) {
    throw ProtocolError("bad_field", printable_field(e.field) + ": " + e.problem);
  }
  return r;
}

}  // namespace quadcrl::daemon
