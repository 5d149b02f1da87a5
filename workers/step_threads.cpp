#include "workers/step_threads.hpp"

#include <stdexcept>

namespace quadcrl::workers {

StepThreads::StepThreads(int threads, void (*on_start)(), void (*on_exit)())
    : start_(threads >= 1 ? threads : 1), done_(threads >= 1 ? threads : 1) {
  if (threads < 1 || threads > 256) throw std::invalid_argument("rollout threads must be in [1, 256]");
  errors_.resize(static_cast<std::size_t>(threads));
  helpers_.reserve(static_cast<std::size_t>(threads - 1));
  for (int slice = 1; slice < threads; ++slice)
    helpers_.emplace_back([this, slice, on_start, on_exit] { helper_loop(slice, on_start, on_exit); });
}

StepThreads::~StepThreads() {
  if (helpers_.empty()) return;
  stopping_.store(true, std::memory_order_relaxed);  // published by the barrier
  start_.arrive_and_wait();
  helpers_.clear();  // joins
}

// The barriers order everything: what the caller wrote before start_ is seen by the
// helpers, and what they wrote before done_ by the caller.
void StepThreads::dispatch() {
  start_.arrive_and_wait();
  run_slice(0);
  done_.arrive_and_wait();
  std::exception_ptr first;
  for (std::exception_ptr& error : errors_) {
    if (!first) first = error;
    error = nullptr;
  }
  if (first) std::rethrow_exception(first);
}

void StepThreads::run_slice(int slice) {
  try {
    work_(work_arg_, slice);
  } catch (...) {
    errors_[static_cast<std::size_t>(slice)] = std::current_exception();
  }
}

void StepThreads::helper_loop(int slice, void (*on_start)(), void (*on_exit)()) {
  if (on_start != nullptr) on_start();
  for (;;) {
    start_.arrive_and_wait();
    if (stopping_.load(std::memory_order_relaxed)) break;
    run_slice(slice);
    done_.arrive_and_wait();
  }
  if (on_exit != nullptr) on_exit();
}

}  // namespace quadcrl::workers
