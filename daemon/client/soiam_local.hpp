// What the client's SOIAM commands share: a data pool from a memory file (or a new one with
// the given SOINN parameters), its sizes as a table, and learning over soiamd in batches
// that fit a request. Calls to soiamd throw DaemonRefusal (refused) or std::runtime_error
// (unreachable, connection lost). Not thread-safe.
#pragma once

#include <filesystem>
#include <span>

#include <CLI/CLI.hpp>

#include "daemon/soiamd/pool_options_cli.hpp"
#include "daemon/soiamd/soiam_client.hpp"
#include "policy/soiam/data_pool.hpp"
#include "workers/demos/soiam_controller.hpp"

namespace quadcrl::daemon {

struct SoiamMemoryOptions {
  policy::soiam::PoolConfig pool;
  PoolChoice choice;  // pool.options of a memory created here
};

// --age-max, --lambda, --eta and --pool, --recall, --neighbours: a memory created here.
void add_soiam_memory_options(CLI::App& command, SoiamMemoryOptions& options);

// The file's memory when it exists (throws std::runtime_error if it is damaged), else empty.
policy::soiam::DataPool load_or_create_pool(const std::filesystem::path& memory, const SoiamMemoryOptions& options);
void print_pool_sizes(const policy::soiam::DataPool& pool);

// Learns one flight's samples in requests of at most kMaxLearnSamples (overlapping by ω − 1
// and the teacher's delay, so that every window is learned once, as from the whole flight).
policy::soiam::DemonstrationLearned learn_in_batches(SoiamClient& client, std::span<const policy::soiam::Sample> samples,
                                                     policy::soiam::Planes planes, int teacher_delay_steps = -1);
// Saves the pool (its memories and options) atomically; throws std::system_error naming the path.
void save_pool(const std::filesystem::path& memory, const policy::soiam::DataPool& pool);

// soiamd as the memory of a SOIAM flight.
class RemoteSoiamMemory final : public workers::SoiamMemory {
 public:
  explicit RemoteSoiamMemory(const std::string& socket_path) : client_(socket_path) {}
  bool recall(const policy::soiam::Window& window, policy::soiam::Recalled& out) override { return client_.recall(window, out); }
  void learn(std::span<const policy::soiam::Sample> samples, policy::soiam::Planes planes) override {
    learn_in_batches(client_, samples, planes);
  }

 private:
  SoiamClient client_;
};

}  // namespace quadcrl::daemon
