// Runs one piece of work on several threads at once and waits for all of them: the
// calling thread takes slice 0, each helper thread one of the others. Made for a rollout's
// environment steps, so a serial job uses the cores it is given. Between calls a helper
// spins a little (a rollout calls every ≈ 30 µs, less than a sleeping thread takes to wake)
// and then sleeps, so it holds no core while the update runs; a call allocates nothing.
//
// One caller at a time. A process forked while it exists has no helper threads: the child
// must not call run() (the rollout's children, evaluations, build their own collectors).
#pragma once

#include <atomic>
#include <cstdint>
#include <exception>
#include <thread>
#include <vector>

namespace quadcrl::workers {

class StepThreads {
 public:
  // `threads` ≥ 1; 1 runs everything on the caller. `on_start` runs first on each helper
  // thread (e.g. the simulator's per-thread set-up) and `on_exit` last.
  StepThreads(int threads, void (*on_start)(), void (*on_exit)());
  ~StepThreads();
  StepThreads(const StepThreads&) = delete;
  StepThreads& operator=(const StepThreads&) = delete;

  int size() const { return static_cast<int>(helpers_.size()) + 1; }

  // body(slice) for slice = 0 … size() − 1, concurrently; returns when every slice is done,
  // rethrowing the exception of the lowest slice that threw.
  template <class Body>
  void run(Body& body) {
    if (helpers_.empty()) return body(0);
    work_ = [](void* b, int slice) { (*static_cast<Body*>(b))(slice); };
    work_arg_ = &body;
    dispatch();
  }

 private:
  void dispatch();
  void run_slice(int slice);
  void helper_loop(int slice, void (*on_start)(), void (*on_exit)());

  // A call: the caller bumps `generation_` (release: the work and its inputs are seen by
  // whoever sees the new value); each helper decrements `pending_` when its slice is done.
  std::atomic<std::uint64_t> generation_{0};
  std::atomic<int> pending_{0};
  std::atomic<bool> stopping_{false};
  void (*work_)(void*, int) = nullptr;
  void* work_arg_ = nullptr;
  std::vector<std::exception_ptr> errors_;  // one per slice
  std::vector<std::jthread> helpers_;
};

}  // namespace quadcrl::workers
