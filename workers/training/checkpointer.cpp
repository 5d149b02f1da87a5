#include "workers/training/checkpointer.hpp"

#include "policy/io/atomic_file.hpp"

namespace quadcrl::workers {

Checkpointer::Checkpointer(std::filesystem::path path, int every, int keep, std::int64_t updates)
    : path_(std::move(path)), keep_(keep), schedule_(every, updates) {
  policy::remove_abandoned_temporaries(path_);  // of checkpoint writes killed half-way
}

void Checkpointer::save_if_due(std::int64_t updates, bool asked,
                               const std::function<std::optional<policy::Checkpoint>()>& snapshot) {
  if (!schedule_.due(updates) && !asked) return;
  if (const auto state = snapshot()) save(*state);
  schedule_.done(updates);
}

void Checkpointer::save(const policy::Checkpoint& state) const { policy::save_checkpoint(path_, state, keep_); }

}  // namespace quadcrl::workers
