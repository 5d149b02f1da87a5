// Writing files so that a reader sees either the old content or the whole new content,
// never a torn file: write a temporary file beside the target, fsync it, rename it over the
// target, fsync the directory.
#pragma once

#include <filesystem>
#include <optional>
#include <string_view>

#include "faults/crash_point.hpp"

namespace quadcrl::policy {

// Throws std::system_error naming the path and the failed call (ENOSPC on a full disk, ...);
// the previous file, if any, is left untouched and the temporary file removed. `midway`
// names the crash point passed with half of the temporary file written (a torn write).
void write_file_atomically(const std::filesystem::path& path, std::string_view content,
                           std::optional<faults::CrashPoint> midway = std::nullopt);

// A temporary name in the same directory as `path`, for writers (like gnuplot) that need
// to write the file themselves before it is renamed into place.
std::filesystem::path temporary_sibling(const std::filesystem::path& path);

// Removes the temporary files that writers of `path` killed mid-write left beside it
// (temporary_sibling names them after their process, so no later write replaces them); a
// live writer's stays. Returns how many it removed.
int remove_abandoned_temporaries(const std::filesystem::path& path);
// The same for every file of `dir`, in one pass over it.
int remove_abandoned_temporaries_in(const std::filesystem::path& dir);

// Renames `from` over `to` and fsyncs the directory; throws std::system_error.
void commit_file(const std::filesystem::path& from, const std::filesystem::path& to);

// Removes `path` (gone already is fine) and fsyncs its directory; throws std::system_error.
void remove_file_durably(const std::filesystem::path& path);

}  // namespace quadcrl::policy
