#include "daemon/client/progress.hpp"

#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <string>

#include "core/clock.hpp"

namespace quadcrl::daemon {

namespace {

std::string clock_text(double seconds) {
  const long s = std::lround(std::max(seconds, 0.0));
  char text[32];
  std::snprintf(text, sizeof text, "%ld:%02ld:%02ld", s / 3600, s / 60 % 60, s % 60);
  return text;
}

}  // namespace

ProgressBar::ProgressBar(std::int64_t total_steps, std::int64_t start_steps, double max_seconds)
    : total_steps_(total_steps),
      start_steps_(start_steps),
      max_seconds_(max_seconds),
      terminal_(::isatty(STDERR_FILENO) == 1),
      start_s_(monotonic_s()),
      last_line_s_(start_s_) {}

void ProgressBar::update(const workers::UpdateReport& r) {
  const double now = monotonic_s(), elapsed = now - start_s_;
  const double by_steps = static_cast<double>(r.counters.env_steps - start_steps_) /
                          static_cast<double>(std::max<std::int64_t>(total_steps_ - start_steps_, 1));
  const double fraction = std::clamp(max_seconds_ > 0 ? std::max(by_steps, elapsed / max_seconds_) : by_steps, 0.0, 1.0);
  const double rate = static_cast<double>(r.counters.env_steps - start_steps_) / std::max(elapsed, 1e-9);
  const double eta = fraction > 0 ? elapsed * (1.0 - fraction) / fraction : 0.0;
  if (terminal_) {
    constexpr int kWidth = 30;
    const int filled = static_cast<int>(fraction * kWidth);
    std::fprintf(stderr, "\r[%s%s] %3.0f%%  %lld steps  update %lld  return %10.3f  %6.0f steps/s  ETA %s ",
                 std::string(filled, '#').c_str(), std::string(kWidth - filled, '.').c_str(), 100 * fraction,
                 static_cast<long long>(r.counters.env_steps), static_cast<long long>(r.counters.updates), r.mean_return, rate,
                 clock_text(eta).c_str());
    drawn_ = true;
  } else if (now - last_line_s_ >= 2.0) {
    std::fprintf(stderr, "train: %lld steps (%.0f%%), update %lld, return %.3f, %.0f steps/s, ETA %s\n",
                 static_cast<long long>(r.counters.env_steps), 100 * fraction, static_cast<long long>(r.counters.updates),
                 r.mean_return, rate, clock_text(eta).c_str());
    last_line_s_ = now;
  }
  std::fflush(stderr);
}

void ProgressBar::finish() {
  if (drawn_) std::fprintf(stderr, "\n");
}

}  // namespace quadcrl::daemon
