#include "workers/checkpointer.hpp"

#include <string>
#include <system_error>

namespace quadcrl::workers {

namespace {

// The temporary files of checkpoint writes killed half-way (policy::temporary_sibling names
// them after the writing process, so no later write replaces them). Only the job's own
// process writes its folder's checkpoint, and it has not started writing yet.
void remove_killed_writes(const std::filesystem::path& path) {
  const std::string prefix = path.filename().string() + ".tmp.";
  std::error_code ignored;
  for (const auto& entry : std::filesystem::directory_iterator(path.parent_path(), ignored))
    if (entry.path().filename().string().starts_with(prefix)) std::filesystem::remove(entry.path(), ignored);
}

}  // namespace

Checkpointer::Checkpointer(std::filesystem::path path, int every, int keep, std::int64_t updates)
    : path_(std::move(path)), keep_(keep), schedule_(every, updates) {
  remove_killed_writes(path_);
}

void Checkpointer::save_if_due(std::int64_t updates, bool asked,
                               const std::function<std::optional<policy::Checkpoint>()>& snapshot) {
  if (!schedule_.due(updates) && !asked) return;
  if (const auto state = snapshot()) save(*state);
  schedule_.done(updates);
}

void Checkpointer::save(const policy::Checkpoint& state) const { policy::save_checkpoint(path_, state, keep_); }

}  // namespace quadcrl::workers
