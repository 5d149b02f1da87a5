// The SOIAM memory file: named associative memories (a data pool's networks) with every
// node, win count, edge and age, so that learning continues where it stopped.
//
// Format (little-endian): magic "QCRLSOIM", u32 version, u32 memory count, per memory its
// name, shape, SOINN configuration, inputs seen, nodes (weights, wins) and edges (each once,
// with its age); then a CRC-32 of all preceding bytes. Written atomically (temporary file,
// fsync, rename): a crash leaves the previous file (faults::CrashPoint::kMemorySave dies with
// half the temporary file written).
#pragma once

#include <filesystem>
#include <string>
#include <utility>
#include <vector>

#include "policy/soiam/associative_memory.hpp"

namespace quadcrl::policy::soiam {

inline constexpr std::uint32_t kMemoryFileVersion = 1;

using NamedMemories = std::vector<std::pair<std::string, AssociativeMemory>>;

std::string serialize_memories(const NamedMemories& memories);
// Throws std::runtime_error saying what is wrong: not a memory file, another version,
// truncated, damaged (CRC mismatch), inconsistent.
NamedMemories parse_memories(const std::string& bytes);

// Checks the magic and the version from a file's first policy::kFrameHeaderBytes (what a
// daemon checks before it reads a whole file); throws std::runtime_error.
void check_memory_file_head(const std::string& head);

// Throws std::system_error naming the path (ENOSPC, …); the previous file stays.
void save_memory_file(const std::filesystem::path& path, const NamedMemories& memories);
// Throws std::runtime_error naming the path and the problem.
NamedMemories load_memory_file(const std::filesystem::path& path);

}  // namespace quadcrl::policy::soiam
