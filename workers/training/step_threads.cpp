#include "workers/training/step_threads.hpp"

#include <chrono>
#include <stdexcept>

namespace quadcrl::workers {

namespace {

// How long a helper spins for the next call before it sleeps.
constexpr auto kSpinFor = std::chrono::microseconds(200);

void cpu_relax() { __builtin_ia32_pause(); }

}  // namespace

StepThreads::StepThreads(int threads, void (*on_start)(), void (*on_exit)()) {
  if (threads < 1 || threads > 256) throw std::invalid_argument("rollout threads must be in [1, 256]");
  errors_.resize(static_cast<std::size_t>(threads));
  helpers_.reserve(static_cast<std::size_t>(threads - 1));
  for (int slice = 1; slice < threads; ++slice)
    helpers_.emplace_back([this, slice, on_start, on_exit] { helper_loop(slice, on_start, on_exit); });
}

StepThreads::~StepThreads() {
  if (helpers_.empty()) return;
  stopping_.store(true, std::memory_order_relaxed);
  generation_.fetch_add(1, std::memory_order_release);  // publishes stopping_
  generation_.notify_all();
  helpers_.clear();  // joins
}

void StepThreads::dispatch() {
  pending_.store(static_cast<int>(helpers_.size()), std::memory_order_relaxed);
  generation_.fetch_add(1, std::memory_order_release);
  generation_.notify_all();
  run_slice(0);
  // Acquire: the helpers' writes (their slices' results) are seen from here on.
  while (pending_.load(std::memory_order_acquire) != 0) cpu_relax();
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
  std::uint64_t seen = 0;
  for (;;) {
    const auto spin_until = std::chrono::steady_clock::now() + kSpinFor;
    while (generation_.load(std::memory_order_acquire) == seen && std::chrono::steady_clock::now() < spin_until) cpu_relax();
    generation_.wait(seen, std::memory_order_acquire);  // returns at once if it moved
    seen = generation_.load(std::memory_order_acquire);
    if (stopping_.load(std::memory_order_relaxed)) break;
    run_slice(slice);
    pending_.fetch_sub(1, std::memory_order_release);
  }
  if (on_exit != nullptr) on_exit();
}

}  // namespace quadcrl::workers
