#include "daemon/soiamd/pool_options_cli.hpp"

#include <stdexcept>

namespace quadcrl::daemon {

void add_pool_options(CLI::App& command, PoolChoice& c) {
  command
      .add_option("--pool", c.pool,
                  "A new memory's data pool: improved (the teacher's delay undone, 3 nearest nodes, the mean command in the key) "
                  "| thesis")
      ->capture_default_str()
      ->check(CLI::IsMember({"improved", "thesis"}));
  command
      .add_option("--recall", c.recall,
                  "A new memory's recall: nodes (the k nearest) | cluster (the winner's SOINN cluster mean)")
      ->check(CLI::IsMember({"nodes", "cluster"}));
  command
      .add_option("--neighbours", c.neighbours,
                  "A new memory's k of --recall nodes (inverse-distance weighted; default: the pool's)")
      ->check(CLI::Range(1, 64));
  command
      .add_option(
          "--command-key", c.command_key,
          "A new memory's key group of the commands flown before: none | last (a step before) | mean (their running mean)")
      ->check(CLI::IsMember({"none", "last", "mean"}));
}

policy::soiam::PoolOptions pool_options(const PoolChoice& c) {
  if (c.pool != "improved" && c.pool != "thesis")
    throw std::invalid_argument("pool must be improved or thesis (not '" + c.pool + "')");
  policy::soiam::PoolOptions o =
      c.pool == "improved" ? policy::soiam::PoolOptions::improved() : policy::soiam::PoolOptions::thesis();
  if (!c.recall.empty()) o.recall = policy::soiam::parse_recall_method(c.recall);
  if (c.neighbours != 0) o.neighbours = c.neighbours;
  if (!c.command_key.empty()) o.command_key = policy::soiam::parse_command_key(c.command_key);
  o.validate();
  return o;
}

}  // namespace quadcrl::daemon
