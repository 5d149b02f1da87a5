#include "daemon/common/work_queue.hpp"

#include <poll.h>
#include <pthread.h>
#include <signal.h>
#include <sys/eventfd.h>
#include <unistd.h>

#include <cerrno>
#include <cstdint>
#include <system_error>

namespace quadcrl::daemon {

namespace {

// Neither half may throw (the header says so): one that does ends the daemon here, where it
// is seen, rather than leaving a client's reply unsent.
void run_half(const std::function<void()>& half) noexcept { half(); }

}  // namespace

WorkQueue::WorkQueue(std::string name) {
  event_fd_ = ::eventfd(0, EFD_CLOEXEC | EFD_NONBLOCK);
  if (event_fd_ < 0) throw std::system_error(errno, std::generic_category(), "eventfd for " + name);
  // Every signal blocked in the thread from its first instruction (it inherits this mask):
  // the daemon takes its signals through a signalfd on the loop's thread.
  sigset_t all, old;
  sigfillset(&all);
  ::pthread_sigmask(SIG_SETMASK, &all, &old);
  thread_ = std::thread([this] { run(); });
  ::pthread_sigmask(SIG_SETMASK, &old, nullptr);
  ::pthread_setname_np(thread_.native_handle(), name.substr(0, 15).c_str());
}

WorkQueue::~WorkQueue() {
  {
    const std::lock_guard lock(mutex_);
    stopping_ = true;
  }
  wake_.notify_one();
  thread_.join();
  ::close(event_fd_);
}

void WorkQueue::post(std::function<void()> work, std::function<void()> done) {
  {
    const std::lock_guard lock(mutex_);
    queued_.push_back({std::move(work), std::move(done)});
  }
  ++pending_;
  wake_.notify_one();
}

void WorkQueue::run() {
  std::unique_lock lock(mutex_);
  for (;;) {
    wake_.wait(lock, [&] { return stopping_ || !queued_.empty(); });
    if (queued_.empty()) return;  // stopping, and nothing left to do
    Piece piece = std::move(queued_.front());
    queued_.pop_front();
    lock.unlock();
    run_half(piece.work);
    lock.lock();
    finished_.push_back(std::move(piece));
    const std::uint64_t one = 1;
    [[maybe_unused]] const ssize_t n = ::write(event_fd_, &one, sizeof one);
  }
}

void WorkQueue::finish() {
  std::uint64_t count = 0;
  [[maybe_unused]] const ssize_t n = ::read(event_fd_, &count, sizeof count);
  std::deque<Piece> finished;
  {
    const std::lock_guard lock(mutex_);
    finished.swap(finished_);
  }
  for (const Piece& piece : finished) {
    --pending_;
    run_half(piece.done);
  }
}

void WorkQueue::drain() {
  while (pending_ > 0) {
    pollfd ready{event_fd_, POLLIN, 0};
    ::poll(&ready, 1, -1);
    finish();
  }
}

}  // namespace quadcrl::daemon
