#include "daemon/client/soiam_local.hpp"

#include <algorithm>
#include <cstdio>

#include "policy/soiam/memory_file.hpp"

namespace quadcrl::daemon {

namespace {

constexpr std::size_t kLearnBatch = 10000;  // samples per request, well inside soiamd's limit

// The delay soiamd's pool undoes when it learns with `teacher_delay_steps` (-1: its own).
int delay_undone(SoiamClient& client, int teacher_delay_steps) {
  const nlohmann::json pool = client.request({{"cmd", "stats"}}).at("pool");
  if (!pool.at("undo_teacher_delay").get<bool>()) return 0;
  return teacher_delay_steps >= 0 ? teacher_delay_steps : pool.at("teacher_delay_steps").get<int>();
}

}  // namespace

void add_soiam_memory_options(CLI::App& command, SoiamMemoryOptions& o) {
  auto& s = o.pool.soinn;
  command.add_option("--age-max", s.age_max, "SOINN: edges older than this are removed (a new memory)")
      ->check(CLI::Range(1, 1 << 30))
      ->capture_default_str();
  command.add_option("--lambda", s.lambda, "SOINN: sparse nodes are deleted every λ inputs (a new memory)")
      ->check(CLI::Range(1, 1 << 30))
      ->capture_default_str();
  command.add_option("--eta", s.eta, "SOINN: nodes with fewer neighbours are deleted (a new memory)")
      ->check(CLI::Range(0, 1 << 20))
      ->capture_default_str();
  add_pool_options(command, o.choice);
}

void save_pool(const std::filesystem::path& memory, const policy::soiam::DataPool& pool) {
  policy::soiam::save_memory_file(memory, pool.memories(), pool.options());
}

policy::soiam::DataPool load_or_create_pool(const std::filesystem::path& memory, const SoiamMemoryOptions& o) {
  if (!std::filesystem::exists(memory)) {
    policy::soiam::PoolConfig config = o.pool;
    config.options = pool_options(o.choice);
    return policy::soiam::DataPool(config);
  }
  return policy::soiam::DataPool(o.pool, policy::soiam::load_memory_file(memory));
}

void print_pool_sizes(const policy::soiam::DataPool& pool) {
  for (const auto& [name, memory] : pool.memories()) {
    std::printf("  %-8s %7d nodes %8lld edges %6d clusters %10lld inputs\n", name.c_str(), memory.network().size(),
                static_cast<long long>(memory.network().edge_count()), memory.network().cluster_count(),
                static_cast<long long>(memory.network().inputs_seen()));
  }
}

policy::soiam::DemonstrationLearned learn_in_batches(SoiamClient& client, std::span<const policy::soiam::Sample> samples,
                                                     policy::soiam::Planes planes, int teacher_delay_steps) {
  policy::soiam::DemonstrationLearned total;
  // Each batch after the first reaches back by a window less one and by the teacher's delay,
  // so that the windows at its start — which pair commands with positions that many steps
  // earlier — are learned as from the whole demonstration, once.
  const std::size_t back =
      samples.size() <= kLearnBatch ? 0 : static_cast<std::size_t>(delay_undone(client, teacher_delay_steps));
  for (std::size_t begin = 0; begin + policy::soiam::kWindow <= samples.size(); begin += kLearnBatch) {
    const std::size_t start = begin - std::min(begin, back);
    const std::size_t end = std::min(samples.size(), begin + kLearnBatch + policy::soiam::kWindow - 1);
    const auto l = client.learn(samples.subspan(start, end - start), planes, teacher_delay_steps);
    total.windows += l.windows;
    total.fine += l.fine;
  }
  return total;
}

}  // namespace quadcrl::daemon
