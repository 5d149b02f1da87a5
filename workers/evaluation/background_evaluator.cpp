#include "workers/evaluation/background_evaluator.hpp"

#include <fcntl.h>
#include <poll.h>
#include <sched.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <stdexcept>
#include <string_view>
#include <system_error>
#include <type_traits>

#include "workers/supervision/child_process.hpp"

namespace quadcrl::workers {

namespace {

static_assert(std::is_trivially_copyable_v<EvalSummary>, "the summary crosses a pipe as bytes");

void write_all(int fd, std::string_view bytes) {
  while (!bytes.empty()) {
    const ssize_t n = ::write(fd, bytes.data(), bytes.size());
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) return;  // the runner is gone or stopped listening: nobody to tell
    bytes.remove_prefix(static_cast<std::size_t>(n));
  }
}

// The child's side: the summary's bytes and code 0, or the error's text and code 1.
int measure_into(int fd, const EvalLog& log, const policy::Checkpoint& checkpoint, const std::string& task,
                 const sim::EnvOptions& env) {
  try {
    const EvalSummary s = log.measure(checkpoint, task, env);
    write_all(fd, std::string_view(reinterpret_cast<const char*>(&s), sizeof s));
    return 0;
  } catch (const std::exception& e) {
    write_all(fd, e.what());
    return 1;
  }
}

int wait_for(pid_t pid) {
  int status = 0;
  while (::waitpid(pid, &status, 0) < 0 && errno == EINTR) {
  }
  return status;
}

// SCHED_IDLE or SCHED_OTHER, which take no priority. Failing, the child runs as it was.
void set_scheduler(pid_t child, int policy) {
  const sched_param no_priority{};
  ::sched_setscheduler(child, policy, &no_priority);
}

}  // namespace

BackgroundEvaluator::BackgroundEvaluator(const std::filesystem::path& out_dir, const RunBudget& budget, std::string task,
                                         sim::EnvOptions env, std::int64_t updates, double idle_cores_for_s)
    : log_(out_dir, budget.eval_episodes),
      task_(std::move(task)),
      env_(std::move(env)),
      idle_cores_for_s_(idle_cores_for_s),
      schedule_(budget.eval_every, updates) {}

BackgroundEvaluator::~BackgroundEvaluator() {
  if (child_ > 0) {
    ::kill(child_, SIGKILL);
    wait_for(child_);
  }
  if (pipe_ >= 0) ::close(pipe_);
}

void BackgroundEvaluator::poll(std::int64_t updates, const std::function<std::optional<policy::Checkpoint>()>& snapshot) {
  if (child_ > 0 && !collect()) {
    if (idle_ && std::chrono::steady_clock::now() - started_ >= std::chrono::duration<double>(idle_cores_for_s_))
      raise_to_normal_priority();
    return;
  }
  if (!schedule_.due(updates)) return;
  if (auto state = snapshot()) start(std::move(*state));
  schedule_.done(updates);
}

void BackgroundEvaluator::finish() {
  // The job is ending and waits for this evaluation: on a machine other work keeps busy,
  // one on idle cores only would hold it up for minutes.
  raise_to_normal_priority();
  while (child_ > 0) {
    pollfd readable{pipe_, POLLIN, 0};
    ::poll(&readable, 1, -1);  // EINTR included: collect() tells
    collect();
  }
}

void BackgroundEvaluator::start(policy::Checkpoint snapshot) {
  int ends[2];
  if (::pipe2(ends, O_CLOEXEC) != 0) throw std::system_error(errno, std::generic_category(), "pipe for an evaluation");
  evaluating_ = std::move(snapshot);
  received_.clear();
  try {
    child_ = fork_child(
        [&] {
          ::close(ends[0]);
          return measure_into(ends[1], log_, evaluating_, task_, env_);
        },
        "evaluation");
  } catch (...) {
    ::close(ends[0]);
    ::close(ends[1]);
    throw;
  }
  ::close(ends[1]);  // so the child's exit is the end of the pipe
  started_ = std::chrono::steady_clock::now();
  idle_ = idle_cores_for_s_ > 0;
  if (idle_) set_scheduler(child_, SCHED_IDLE);
  pipe_ = ends[0];
  ::fcntl(pipe_, F_SETFL, O_NONBLOCK);
}

void BackgroundEvaluator::raise_to_normal_priority() {
  if (child_ <= 0 || !idle_) return;
  set_scheduler(child_, SCHED_OTHER);
  idle_ = false;
}

bool BackgroundEvaluator::collect() {
  char buffer[4096];
  for (;;) {
    const ssize_t n = ::read(pipe_, buffer, sizeof buffer);
    if (n > 0)
      received_.append(buffer, static_cast<std::size_t>(n));
    else if (n < 0 && errno == EINTR)
      continue;
    else if (n < 0 && errno == EAGAIN)
      return false;
    else
      break;  // the end: the child has exited
  }
  ::close(pipe_);
  pipe_ = -1;
  const int status = wait_for(child_);
  child_ = 0;
  record(status);
  return true;
}

void BackgroundEvaluator::record(int status) {
  const bool measured = WIFEXITED(status) && WEXITSTATUS(status) == 0 && received_.size() == sizeof(EvalSummary);
  if (!measured)
    throw std::runtime_error("the evaluation at update " + std::to_string(evaluating_.counters.updates) + " " +
                             describe_exit(status) + (received_.empty() ? "" : ": " + received_));
  EvalSummary summary;
  std::memcpy(&summary, received_.data(), sizeof summary);
  log_.record(evaluating_, summary);
}

}  // namespace quadcrl::workers
