#include "policy/soiam/memory_file.hpp"

#include <algorithm>
#include <cstring>
#include <stdexcept>
#include <unordered_set>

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
  std::unordered_set<std::uint64_t> seen;
  for (std::int64_t e = 0; e < edges; ++e) {
    const auto a = r.get<std::int32_t>(), b = r.get<std::int32_t>(), age = r.get<std::int32_t>();
    const auto low = static_cast<std::uint32_t>(std::min(a, b)), high = static_cast<std::uint32_t>(std::max(a, b));
    if (!seen.insert(std::uint64_t{low} << 32 | high).second) throw std::runtime_error("inconsistent (an edge given twice)");
    net.add_edge(a, b, age);
  }
  return m;
}

void put_options(Writer& w, const PoolOptions& o) {
  w.put(static_cast<std::int32_t>(o.teacher_delay_steps));
  w.put(static_cast<std::uint8_t>(o.undo_teacher_delay));
  w.put(static_cast<std::uint8_t>(o.recall));
  w.put(static_cast<std::int32_t>(o.neighbours));
  w.put(static_cast<std::uint8_t>(o.command_key));
  w.put(o.command_key_scale);
}

PoolOptions get_options(Reader& r) {
  PoolOptions o;
  o.teacher_delay_steps = r.get<std::int32_t>();
  o.undo_teacher_delay = r.get<std::uint8_t>() != 0;
  const auto recall = r.get<std::uint8_t>();
  if (recall > static_cast<std::uint8_t>(RecallMethod::kCluster))
    throw std::runtime_error("inconsistent (unknown recall method)");
  o.recall = static_cast<RecallMethod>(recall);
  o.neighbours = r.get<std::int32_t>();
  const auto key = r.get<std::uint8_t>();
  if (key > static_cast<std::uint8_t>(CommandKey::kMean)) throw std::runtime_error("inconsistent (unknown command key)");
  o.command_key = static_cast<CommandKey>(key);
  o.command_key_scale = r.get<double>();
  try {
    o.validate();
  } catch (const std::invalid_argument& e) {
    throw std::runtime_error(std::string("inconsistent (") + e.what() + ")");
  }
  return o;
}

// The version of a file's head (magic checked): the current one or the oldest still read.
std::uint32_t readable_version(const std::string& head) {
  std::uint32_t stored = 0;
  if (head.size() >= kFrameHeaderBytes) std::memcpy(&stored, head.data() + sizeof kMagic, sizeof stored);
  const std::uint32_t version = stored == kOldestMemoryFileVersion ? kOldestMemoryFileVersion : kMemoryFileVersion;
  check_header(head, kMagic, version, "SOIAM memory file");
  return version;
}

}  // namespace

const char* recall_method_name(RecallMethod method) { return method == RecallMethod::kCluster ? "cluster" : "nodes"; }

RecallMethod parse_recall_method(const std::string& name) {
  for (RecallMethod m : {RecallMethod::kNodes, RecallMethod::kCluster})
    if (name == recall_method_name(m)) return m;
  throw std::invalid_argument("unknown recall method '" + name.substr(0, 64) + "' (expected nodes or cluster)");
}

const char* command_key_name(CommandKey key) {
  return key == CommandKey::kLast ? "last" : key == CommandKey::kMean ? "mean" : "none";
}

CommandKey parse_command_key(const std::string& name) {
  for (CommandKey k : {CommandKey::kNone, CommandKey::kLast, CommandKey::kMean})
    if (name == command_key_name(k)) return k;
  throw std::invalid_argument("unknown command key '" + name.substr(0, 64) + "' (expected none, last or mean)");
}

PoolOptions PoolOptions::improved() {
  PoolOptions o;
  o.undo_teacher_delay = true;
  o.neighbours = 3;  // measured best of 1–8 and the cluster mean (docs/results.md)
  o.command_key = CommandKey::kMean;
  return o;
}

void PoolOptions::validate() const {
  if (teacher_delay_steps < 0 || teacher_delay_steps > kMaxTeacherDelaySteps)
    throw std::invalid_argument("pool options: teacher delay must be in [0, " + std::to_string(kMaxTeacherDelaySteps) +
                                "] steps");
  if (neighbours < 1 || neighbours > 64) throw std::invalid_argument("pool options: neighbours must be in [1, 64]");
  if (!(command_key_scale > 0 && command_key_scale <= 10))
    throw std::invalid_argument("pool options: command key scale must be in (0, 10]");
}

std::string serialize_memories(const NamedMemories& memories, const PoolOptions& options) {
  Writer w;
  w.bytes().append(kMagic, sizeof kMagic);
  w.put(kMemoryFileVersion);
  put_options(w, options);
  w.put(static_cast<std::uint32_t>(memories.size()));
  for (const auto& [name, memory] : memories) put_memory(w, name, memory);
  w.put(crc32(w.bytes().data(), w.bytes().size()));
  return w.bytes();
}

void check_memory_file_head(const std::string& head) { readable_version(head); }

SavedPool parse_memories(const std::string& bytes) {
  const std::uint32_t version = readable_version(bytes);
  Reader r = check_frame(bytes, kMagic, version, "SOIAM memory file");
  SavedPool saved;
  if (version >= 2) saved.options = get_options(r);
  const auto count = r.get<std::uint32_t>();
  if (count > 64) throw std::runtime_error("implausible memory count");
  NamedMemories& out = saved.memories;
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
  return saved;
}

void save_memory_file(const std::filesystem::path& path, const NamedMemories& memories, const PoolOptions& options) {
  policy::write_file_atomically(path, serialize_memories(memories, options), faults::CrashPoint::kMemorySave);
}

SavedPool load_memory_file(const std::filesystem::path& path) { return load_binary_file(path, "memory file", parse_memories); }

ExclusiveLock lock_memory_file(const std::filesystem::path& path) {
  if (path.has_parent_path()) std::filesystem::create_directories(path.parent_path());
  return ExclusiveLock(path.string() + ".lock", "the memory file " + path.string(),
                       "another soiamd or `quadcrl soiam learn` writes it: stop that one, or give this one another --memory");
}

}  // namespace quadcrl::policy::soiam
