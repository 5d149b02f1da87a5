// A file named to be read that is missing, unreadable or not what it should be (a checkpoint,
// a memory, a CSV): the namer's mistake — the command line's bad input (exit code 2) — not a
// failure of the program. A std::runtime_error, so callers that handle any failure to read
// still do.
#pragma once

#include <stdexcept>

namespace quadcrl {

struct BadFileError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

}  // namespace quadcrl
