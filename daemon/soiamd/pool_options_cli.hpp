// The command-line options that choose a new memory's data pool (policy/soiam/memory_file.hpp,
// PoolOptions), shared by soiamd and `quadcrl soiam learn --memory`: --pool improved (the
// default: what PoolOptions::improved() says) or thesis (the thesis's pool), and --recall,
// --neighbours and --command-key on top of either. A loaded
// memory keeps the options it was learned with.
#pragma once

#include <string>

#include <CLI/CLI.hpp>

#include "policy/soiam/memory_file.hpp"

namespace quadcrl::daemon {

struct PoolChoice {
  std::string pool = "improved";  // improved | thesis
  std::string recall;             // empty: the pool's
  int neighbours = 0;             // 0: the pool's
  std::string command_key;        // none | last | mean; empty: the pool's
};

void add_pool_options(CLI::App& command, PoolChoice& choice);
// Throws std::invalid_argument naming the option.
policy::soiam::PoolOptions pool_options(const PoolChoice& choice);

}  // namespace quadcrl::daemon
