// The checkpoint file: everything needed to resume training or fly a policy — the policy and
// value architectures, θ and φ, the observation normaliser and the training counters.
//
// Format (little-endian): magic "QCRLCKPT", u32 format version, then the fields in the
// order of Checkpoint, then a CRC-32 of all preceding bytes. Written atomically (temporary
// file, fsync, rename): a crash leaves the previous checkpoint.
#pragma once

#include <cstdint>
#include <filesystem>
#include <span>
#include <string>
#include <vector>

#include "policy/networks/gaussian_policy.hpp"
#include "policy/networks/observation_normalizer.hpp"

namespace quadcrl::policy {

inline constexpr std::uint32_t kCheckpointVersion = 1;

struct TrainingCounters {
  std::int64_t env_steps = 0;
  // Also numbers the batches' random streams (workers/training/rollout.hpp), so resuming at it
  // continues the run exactly: no generator state needs saving.
  std::int64_t updates = 0;
  std::int64_t episodes = 0;
  double wall_s = 0.0;
  bool operator==(const TrainingCounters&) const = default;
};

struct Checkpoint {
  std::string task;  // e.g. "hover": what the policy was trained on
  PolicySpec policy;
  NetworkSpec value;
  std::vector<float> theta, phi;
  ObservationNormalizer normalizer;
  TrainingCounters counters;
};

// Throws std::system_error (with the path) when the file cannot be written. With keep > 1
// the previous keep − 1 versions stay beside it, newest first: checkpoint.1.qcrl, … Before
// the new one is written they move up one place, oldest first, each step a hard link under a
// temporary name renamed over the older name; so a kill at any moment leaves `path` whole
// and every older name holding a whole version (a save killed after its rotation leaves one
// version under two names). Crash points: checkpoint-rotate:n dies in the n-th step of the
// process's rotations (keep − 1 per save), with the link made and not yet renamed;
// checkpoint-write dies with half of the new file's temporary file written.
void save_checkpoint(const std::filesystem::path& path, const Checkpoint& checkpoint, int keep);
// The k-th older version save_checkpoint keeps: checkpoint.qcrl → checkpoint.k.qcrl.
std::filesystem::path older_checkpoint(const std::filesystem::path& path, int k);

// Throws std::runtime_error naming the path and what is wrong: missing, not a checkpoint,
// another format version, truncated, damaged (CRC mismatch), inconsistent sizes.
Checkpoint load_checkpoint(const std::filesystem::path& path);

std::string serialize_checkpoint(const Checkpoint& checkpoint);
// CRC-32 of a parameter vector's bytes: names θ or φ exactly in logs ("resumed from θ …").
std::uint32_t parameters_crc(std::span<const float> parameters);
Checkpoint parse_checkpoint(const std::string& bytes);  // throws std::runtime_error

// The task a checkpoint was trained on, from the file's first kCheckpointHeadBytes (or all of
// a shorter file): checks the magic, the version and the task's name only — what a daemon
// checks before the job process reads the whole file. Throws std::runtime_error.
inline constexpr std::size_t kCheckpointHeadBytes = 4096;
std::string checkpoint_task(const std::string& head);

}  // namespace quadcrl::policy
