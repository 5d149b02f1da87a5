// The SOIAM memory file: named associative memories (a data pool's networks) with every
// node, win count, edge and age, so that learning continues where it stopped.
//
// Format (little-endian): magic "QCRLSOIM", u32 version, (version 2:) the pool's options —
// i32 teacher delay steps, u8 undo delay, u8 recall method, i32 neighbours, u8 command key
// group, f64 its scale —, u32 memory count, per memory its name, shape, SOINN configuration,
// inputs seen, nodes (weights, wins) and edges (each once, with its age); then a CRC-32 of
// all preceding bytes. Version 1 (no options) still loads, as the thesis's pool. Written atomically (temporary file,
// fsync, rename): a crash leaves the previous file (faults::CrashPoint::kMemorySave dies with
// half the temporary file written).
#pragma once

#include <filesystem>
#include <string>
#include <utility>
#include <vector>

#include "core/exclusive_lock.hpp"
#include "policy/soiam/associative_memory.hpp"

namespace quadcrl::policy::soiam {

inline constexpr std::uint32_t kMemoryFileVersion = 2;
inline constexpr std::uint32_t kOldestMemoryFileVersion = 1;

using NamedMemories = std::vector<std::pair<std::string, AssociativeMemory>>;

// How a data pool recalls: from the k nearest nodes (inverse-distance weighted; k = 1 the
// thesis's nearest node), or the win-weighted mean of the winner's SOINN cluster (its
// connected component, at most 64 nodes breadth-first from the winner).
enum class RecallMethod : std::uint8_t { kNodes = 0, kCluster = 1 };
const char* recall_method_name(RecallMethod method);        // "nodes" | "cluster"
RecallMethod parse_recall_method(const std::string& name);  // throws std::invalid_argument

// A key group of the commands flown before (what can remember a steady force, as a PID's
// integral does): none (the thesis's key), the command flown a step before, or the running
// mean of the commands flown before (Sample's mean_*, over ~kCommandMeanSteps steps).
enum class CommandKey : std::uint8_t { kNone = 0, kLast = 1, kMean = 2 };
const char* command_key_name(CommandKey key);           // "none" | "last" | "mean"
CommandKey parse_command_key(const std::string& name);  // throws std::invalid_argument

// What a data pool learns and recalls with beyond the thesis's pool; saved with
// its memories, since they shape what the networks hold. The defaults are the thesis's
// pool (what a version-1 file loads as); improved() is the default of a new memory.
struct PoolOptions {
  int teacher_delay_steps = 0;      // the teacher's reaction delay as estimated (control steps)
  bool undo_teacher_delay = false;  // pair each command with the positions that many steps before
  RecallMethod recall = RecallMethod::kNodes;
  int neighbours = 1;                          // k of RecallMethod::kNodes
  CommandKey command_key = CommandKey::kNone;  // a key group of the commands flown before
  double command_key_scale = 0.1;              // … divided by this (commands in [−1, 1])
  static PoolOptions thesis() { return {}; }
  static PoolOptions improved();
  void validate() const;  // throws std::invalid_argument naming the field
  bool operator==(const PoolOptions&) const = default;
};
inline constexpr int kMaxTeacherDelaySteps = 40;

struct SavedPool {
  PoolOptions options;
  NamedMemories memories;
};

std::string serialize_memories(const NamedMemories& memories, const PoolOptions& options = {});
// Throws std::runtime_error saying what is wrong: not a memory file, another version,
// truncated, damaged (CRC mismatch), inconsistent.
SavedPool parse_memories(const std::string& bytes);

// Checks the magic and the version from a file's first policy::kFrameHeaderBytes (what a
// daemon checks before it reads a whole file); throws std::runtime_error.
void check_memory_file_head(const std::string& head);

// Throws std::system_error naming the path (ENOSPC, …); the previous file stays.
void save_memory_file(const std::filesystem::path& path, const NamedMemories& memories, const PoolOptions& options = {});
// Throws std::runtime_error naming the path and the problem.
SavedPool load_memory_file(const std::filesystem::path& path);

// Makes its holder the one writer of the memory file at `path` (soiamd, `quadcrl soiam learn`):
// the lock of `<path>.lock` (its folder made if missing), held until it is destroyed. Readers
// need none (saves replace the file whole). Throws ResourceInUse naming the other writer's pid.
ExclusiveLock lock_memory_file(const std::filesystem::path& path);

}  // namespace quadcrl::policy::soiam
