// Progress of a training run on stderr: a redrawn bar on a terminal, plain lines (at most
// one every few seconds) when stderr is a file or pipe.
#pragma once

#include <cstdint>

#include "workers/training/serial_trainer.hpp"

namespace quadcrl::daemon {

class ProgressBar {
 public:
  ProgressBar(std::int64_t total_steps, std::int64_t start_steps, double max_seconds);
  void update(const workers::UpdateReport& report);
  void finish();

 private:
  std::int64_t total_steps_, start_steps_;
  double max_seconds_;
  bool terminal_;
  double start_s_, last_line_s_;  // monotonic_s()
  bool drawn_ = false;
};

}  // namespace quadcrl::daemon
