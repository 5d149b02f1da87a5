// A field of a job spec (or of the environment options) that is out of its range, of the
// wrong type, unknown or in conflict with another: named, so that the command line, the
// control protocol and the job table each report it by its name.
#pragma once

#include <stdexcept>
#include <string>

namespace quadcrl::workers {

struct FieldError : std::invalid_argument {
  FieldError(const std::string& field, const std::string& problem)
      : std::invalid_argument(field + ": " + problem), field(field), problem(problem) {}
  std::string field, problem;
};

}  // namespace quadcrl::workers
