// Work a daemon's loop must not wait for — a file written and fsynced, a file the client
// names opened as the client — done on a thread of its own, one piece after another in the
// order posted. Each piece has two halves: `work` runs on the queue's thread and must touch
// nothing the loop owns (it gets copies); `done` runs on the loop's thread, in finish(),
// once the loop's poll saw fd() readable. So the loop never blocks on the work and never
// shares its state with it.
//
// Thread-safety: post(), finish(), drain() and fd() are called from the loop's thread only;
// the queue's own thread touches only the pieces. Neither half may throw (std::terminate):
// each catches what it can fail with and hands it on as data.
//
// The thread blocks every signal: a daemon takes them on its loop's thread (a signalfd).
// Forking while the thread works (the daemon forks its job processes) is safe for a child
// that, like those, uses nothing the work may hold a lock of but malloc and stdio, which
// glibc keeps consistent across fork.
#pragma once

#include <condition_variable>
#include <deque>
#include <functional>
#include <mutex>
#include <string>
#include <thread>

namespace quadcrl::daemon {

class WorkQueue {
 public:
  explicit WorkQueue(std::string name);  // the name is the thread's (pthread_setname_np, 15 bytes)
  // Finishes the pieces posted (their `done` halves are dropped) and joins the thread.
  ~WorkQueue();
  WorkQueue(const WorkQueue&) = delete;
  WorkQueue& operator=(const WorkQueue&) = delete;

  void post(std::function<void()> work, std::function<void()> done);
  // Readable (an eventfd) while finished pieces wait for finish().
  int fd() const { return event_fd_; }
  // Runs the `done` halves of the finished pieces, in order.
  void finish();
  // Waits until every piece posted has finished its work, then runs their `done` halves
  // (for a daemon on its way out, whose loop has stopped).
  void drain();

 private:
  struct Piece {
    std::function<void()> work, done;
  };
  void run();

  int event_fd_ = -1;
  int pending_ = 0;  // the loop's count
  std::mutex mutex_;
  std::condition_variable wake_;
  std::deque<Piece> queued_;    // guarded by mutex_
  std::deque<Piece> finished_;  // guarded by mutex_
  bool stopping_ = false;       // guarded by mutex_
  std::thread thread_;
};

}  // namespace quadcrl::daemon
