#include "policy/soiam/memory_file.hpp"

#include <stdexcept>

#include "policy/io/atomic_file.hpp"
#include "policy/io/binary_io.hpp"

namespace quadcrl::policy::soiam {

namespace {

constexpr char kMagic[8] = {'Q', 'C', 'R', 'L', 'S', 'O', 'I', 'M'};
constexpr std::int64_t kMaxNodes = 10'000'000;

void put_memory(Writer& w, const std::string& name, const AssociativeMemory& m) {
  w.put_string(name);
  const MemoryShape& s = m.shape();
  w.put(static_cast<std::int32_t>(s.key_size));
  w.put(static_cast<std::int32_t>(s.value_size));
  w.put(s.key_scale);
  w.put(s.value_scale);
  const Soinn& net = m.network();
  w.put(static_cast<std::int32_t>(net.config().age_max));
  w.put(static_cast<std::int32_t>(net.config().lambda));
  w.put(static_cast<std::int32_t>(net.config().eta));
  w.put(static_cast<std::int64_t>(net.inputs_seen()));
  w.put(static_cast<std::int64_t>(net.size()));
  for (int i = 0; i < net.size(); ++i) {
    for (int k = 0; k < net.dimension(); ++k) w.put(net.weight(i, k));
    w.put(net.wins(i));
  }
  w.put(static_cast<std::int64_t>(net.edge_count()));
  for (int i = 0; i < net.size(); ++i)
    for (const Edge& e : net.neighbours(i))
      if (i < e.node) {
        w.put(static_cast<std::int32_t>(i));
        w.put(e.node);
        w.put(e.age);
      }
}

AssociativeMemory get_memory(Reader& r, std::string& name) {
  name = r.get_string(256);
  MemoryShape shape;
  shape.key_size = r.get<std::int32_t>();
  shape.value_size = r.get<std::int32_t>();
  shape.key_scale = r.get<double>();
  shape.value_scale = r.get<double>();
  SoinnConfig config;
  config.age_max = r.get<std::int32_t>();
  config.lambda = r.get<std::int32_t>();
  config.eta = r.get<std::int32_t>();
  AssociativeMemory m(shape, config);  // validates shape and configuration
  Soinn& net = m.network();
  net.set_inputs_seen(r.get<std::int64_t>());
  const auto nodes = r.get<std::int64_t>();
  if (nodes < 0 || nodes > kMaxNodes) throw std::runtime_error("implausible node count");
  std::vector<float> w(static_cast<std::size_t>(net.dimension()));
  for (std::int64_t i = 0; i < nodes; ++i) {
    for (float& x : w) x = r.get<float>();
    net.add_node(w, r.get<double>());
  }
  const auto edges = r.get<std::int64_t>();
  if (edges < 0 || edges > nodes * nodes) throw std::runtime_error("implausible edge count");
  for (std::int64_t e = 0; e < edges; ++e) {
    const auto a = r.get<std::int32_t>(), b = r.get<std::int32_t>(), age = r.get<std::int32_t>();
    net.add_edge(a, b, age);
  }
  return m;
}

}  // namespace

std::string serialize_memories(const NamedMemories& memories) {
  Writer w;
  w.bytes().append(kMagic, sizeof kMagic);
  w.put(kMemoryFileVersion);
  w.put(static_cast<std::uint32_t>(memories.size()));
  for (const auto& [name, memory] : memories) put_memory(w, name, memory);
  w.put(crc32(w.bytes().data(), w.bytes().size()));
  return w.bytes();
}

void check_memory_file_head(const std::string& head) { check_header(head, kMagic, kMemoryFileVersion, "SOIAM memory file"); }

NamedMemories parse_memories(const std::string& bytes) {
  Reader r = check_frame(bytes, kMagic, kMemoryFileVersion, "SOIAM memory file");
  const auto count = r.get<std::uint32_t>();
  if (count > 64) throw std::runtime_error("implausible memory count");
  NamedMemories out;
  try {
    for (std::uint32_t k = 0; k < count; ++k) {
      std::string name;
      AssociativeMemory m = get_memory(r, name);
      out.emplace_back(std::move(name), std::move(m));
    }
  } catch (const std::invalid_argument& e) {
    throw std::runtime_error(std::string("inconsistent (") + e.what() + ")");
  }
  if (!r.done()) throw std::runtime_error("trailing bytes");
  return out;
}

void save_memory_file(const std::filesystem::path& path, const NamedMemories& memories) {
  policy::write_file_atomically(path, serialize_memories(memories), faults::CrashPoint::kMemorySave);
}

NamedMemories load_memory_file(const std::filesystem::path& path) {
  return load_binary_file(path, "memory file", parse_memories);
}

}  // namespace quadcrl::policy::soiam
