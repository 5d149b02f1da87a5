#include "policy/checkpoint.hpp"

#include <stdexcept>
#include <string>

#include "faults/crash_point.hpp"
#include "policy/io/atomic_file.hpp"
#include "policy/io/binary_io.hpp"

namespace quadcrl::policy {

namespace {

constexpr char kMagic[8] = {'Q', 'C', 'R', 'L', 'C', 'K', 'P', 'T'};
constexpr std::size_t kMaxTaskName = 256;
constexpr std::int64_t kMaxParameters = std::int64_t{1} << 28;

void put_network(Writer& w, const NetworkSpec& s) {
  w.put(static_cast<std::int32_t>(s.trunk));
  w.put(static_cast<std::int32_t>(s.input_size));
  w.put(static_cast<std::int32_t>(s.hidden_size));
  w.put(static_cast<std::int32_t>(s.trunk_size));
  w.put(static_cast<std::int32_t>(s.output_size));
}

NetworkSpec get_network(Reader& r) {
  NetworkSpec s;
  const auto trunk = r.get<std::int32_t>();
  if (trunk != static_cast<int>(Trunk::kLstm) && trunk != static_cast<int>(Trunk::kMlp))
    throw std::runtime_error("unknown network type");
  s.trunk = static_cast<Trunk>(trunk);
  s.input_size = r.get<std::int32_t>();
  s.hidden_size = r.get<std::int32_t>();
  s.trunk_size = r.get<std::int32_t>();
  s.output_size = r.get<std::int32_t>();
  s.validate();
  return s;
}

}  // namespace

std::uint32_t parameters_crc(std::span<const float> parameters) {
  return crc32(reinterpret_cast<const char*>(parameters.data()), parameters.size_bytes());
}

std::string serialize_checkpoint(const Checkpoint& c) {
  Writer w;
  w.bytes().append(kMagic, sizeof kMagic);
  w.put(kCheckpointVersion);
  w.put_string(c.task);
  put_network(w, c.policy.network());
  w.put(static_cast<std::int32_t>(c.policy.action_size));
  w.put(static_cast<std::int32_t>(c.policy.sigma_head));
  w.put(c.policy.initial_sigma);
  w.put(c.policy.sigma_floor);
  put_network(w, c.value);
  w.put_floats(c.theta);
  w.put_floats(c.phi);
  w.put(c.normalizer.count());
  w.put_doubles(c.normalizer.mean());
  w.put_doubles(c.normalizer.sum_of_squares());
  w.put(c.counters.env_steps);
  w.put(c.counters.updates);
  w.put(c.counters.episodes);
  w.put(c.counters.wall_s);
  w.put(crc32(w.bytes().data(), w.bytes().size()));
  return std::move(w.bytes());
}

Checkpoint parse_checkpoint(const std::string& bytes) {
  Reader r = check_frame(bytes, kMagic, kCheckpointVersion, "quadcrl checkpoint");
  Checkpoint c;
  c.task = r.get_string(kMaxTaskName);
  const NetworkSpec policy_net = get_network(r);
  c.policy.trunk = policy_net.trunk;
  c.policy.observation_size = policy_net.input_size;
  c.policy.hidden_size = policy_net.hidden_size;
  c.policy.trunk_size = policy_net.trunk_size;
  c.policy.action_size = r.get<std::int32_t>();
  const auto head = r.get<std::int32_t>();
  if (head != static_cast<int>(SigmaHead::kSoftplus) && head != static_cast<int>(SigmaHead::kStateIndependent))
    throw std::runtime_error("unknown σ head");
  c.policy.sigma_head = static_cast<SigmaHead>(head);
  c.policy.initial_sigma = r.get<double>();
  c.policy.sigma_floor = r.get<double>();
  c.policy.validate();
  if (!(c.policy.network() == policy_net)) throw std::runtime_error("policy head does not match its network");
  c.value = get_network(r);
  c.theta = r.get_floats(kMaxParameters);
  c.phi = r.get_floats(kMaxParameters);
  const auto count = r.get<double>();
  const Eigen::VectorXd mean = r.get_doubles(4096), m2 = r.get_doubles(4096);
  c.normalizer.restore(count, mean, m2);
  c.counters.env_steps = r.get<std::int64_t>();
  c.counters.updates = r.get<std::int64_t>();
  c.counters.episodes = r.get<std::int64_t>();
  c.counters.wall_s = r.get<double>();
  if (!r.done()) throw std::runtime_error("trailing bytes");
  if (static_cast<std::int64_t>(c.theta.size()) != GaussianPolicy<float>(c.policy).parameter_count() ||
      static_cast<std::int64_t>(c.phi.size()) != Network<float>(c.value).parameter_count() ||
      c.normalizer.size() != c.policy.observation_size || c.value.input_size != c.policy.observation_size)
    throw std::runtime_error("parameter counts do not match the architecture");
  return c;
}

std::string checkpoint_task(const std::string& head) {
  check_header(head, kMagic, kCheckpointVersion, "quadcrl checkpoint");
  Reader r(head, head.size());
  for (std::size_t k = 0; k < kFrameHeaderBytes; ++k) r.get<char>();
  return r.get_string(kMaxTaskName);
}

std::filesystem::path older_checkpoint(const std::filesystem::path& path, int k) {
  std::filesystem::path older = path;
  older.replace_extension(std::to_string(k) + path.extension().string());
  return older;
}

namespace {

// One step of the rotation: `to` becomes another name of `from`, through a hard link under a
// temporary name renamed over `to`, so `to` is its old or its new version at every moment.
// Skipped when `to` already is `from` (a save that died after this step).
void link_over(const std::filesystem::path& from, const std::filesystem::path& to) {
  if (std::filesystem::exists(to) && std::filesystem::equivalent(from, to)) return;
  std::filesystem::path link = to;
  link += ".link";
  std::filesystem::remove(link);  // left by a save that died in this step
  std::filesystem::create_hard_link(from, link);
  faults::crash_point(faults::CrashPoint::kCheckpointRotate);
  std::filesystem::rename(link, to);
}

}  // namespace

void save_checkpoint(const std::filesystem::path& path, const Checkpoint& checkpoint, int keep) {
  const std::string bytes = serialize_checkpoint(checkpoint);
  // Oldest first: checkpoint.{keep−1} ← checkpoint.{keep−2}, …, checkpoint.1 ← checkpoint.qcrl.
  for (int k = keep - 1; k >= 1; --k) {
    const std::filesystem::path newer = k == 1 ? path : older_checkpoint(path, k - 1);
    if (std::filesystem::exists(newer)) link_over(newer, older_checkpoint(path, k));
  }
  write_file_atomically(path, bytes, faults::CrashPoint::kCheckpointWrite);
}

Checkpoint load_checkpoint(const std::filesystem::path& path) { return load_binary_file(path, "checkpoint", parse_checkpoint); }

}  // namespace quadcrl::policy
