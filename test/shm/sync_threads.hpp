// Runs a sync group of `n` threads, each with its own mapping of one fresh store and its own
// SyncGroup — the real barrier and allreduce, in one process so results can be compared.
#pragma once

#include <unistd.h>

#include <exception>
#include <functional>
#include <string>
#include <thread>
#include <vector>

#include "shm/sync_group.hpp"

namespace quadcrl::shm {

inline void run_sync_threads(const std::string& id, int n, std::int64_t buffer_size,
                             const std::function<void(int, SyncGroup&)>& body) {
  const StoreLayout layout{1, 0, n, 16, 0, buffer_size};
  const std::string job = id + "-" + std::to_string(::getpid());
  ParameterStore owner = ParameterStore::create(job, layout);
  std::vector<std::exception_ptr> errors(n);
  std::vector<std::thread> threads;
  for (int w = 0; w < n; ++w)
    threads.emplace_back([&, w] {
      try {
        ParameterStore store = ParameterStore::attach(job, layout);
        SyncGroup group(store, w);
        group.rejoin();
        body(w, group);
      } catch (...) {
        errors[w] = std::current_exception();
      }
    });
  for (std::thread& t : threads) t.join();
  for (const std::exception_ptr& e : errors)
    if (e) std::rethrow_exception(e);
}

}  // namespace quadcrl::shm
