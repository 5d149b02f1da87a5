#include "daemon/client/soiam_learn_command.hpp"

#include <cstdio>
#include <filesystem>

#include "core/clock.hpp"
#include "daemon/client/soiam_local.hpp"
#include "daemon/soiamd/soiam_client.hpp"
#include "policy/soiam/teacher_delay.hpp"
#include "workers/demos/demonstration.hpp"

namespace quadcrl::daemon {

namespace {

using workers::DemoEpisode;

struct LearnOptions {
  std::string demo;
  std::string memory;  // learn here instead of in soiamd
  std::string socket;
  std::int64_t skip = 0;
  std::int64_t max_samples = -1;
  int teacher_delay_steps = -1;  // -1: estimated from the demonstration
  SoiamMemoryOptions local;
};

// The samples from `skip` on, at most `max` (< 0: all), in recording order.
std::vector<DemoEpisode> slice(std::vector<DemoEpisode> episodes, std::int64_t skip, std::int64_t max) {
  std::vector<DemoEpisode> out;
  std::int64_t position = 0, taken = 0;
  for (DemoEpisode& e : episodes) {
    const auto n = static_cast<std::int64_t>(e.samples.size());
    const std::int64_t begin = std::clamp<std::int64_t>(skip - position, 0, n);
    const std::int64_t end = max < 0 ? n : std::clamp<std::int64_t>(begin + (max - taken), begin, n);
    position += n;
    if (end - begin < policy::soiam::kWindow) continue;
    e.samples = {e.samples.begin() + begin, e.samples.begin() + end};
    e.time_s = {e.time_s.begin() + begin, e.time_s.begin() + end};
    taken += end - begin;
    out.push_back(std::move(e));
  }
  return out;
}

// The teacher's reaction delay in control steps: given, or the lag that best explains the
// demonstration's commands from its position errors (policy/soiam/teacher_delay.hpp).
int teacher_delay(const std::vector<DemoEpisode>& episodes, int given) {
  if (given >= 0) return given;
  policy::soiam::TeacherDelayEstimator estimator;
  for (const DemoEpisode& e : episodes) estimator.add(e.samples);
  const int steps = estimator.estimate().steps;
  const auto& e = episodes.front();
  const double period_s = e.time_s.size() > 1 ? e.time_s[1] - e.time_s[0] : 0.0;
  std::printf("quadcrl soiam learn: teacher's reaction delay estimated %d steps (%.2f s)\n", steps, steps * period_s);
  return steps;
}

// Each episode's running means of the commands flown (a pool with a command key learns them).
std::vector<DemoEpisode> with_command_means(std::vector<DemoEpisode> episodes) {
  for (DemoEpisode& e : episodes) policy::soiam::fill_command_means(e.samples);
  return episodes;
}

void run_learn(const LearnOptions& o) {
  const auto episodes = with_command_means(slice(workers::load_demonstration(o.demo), o.skip, o.max_samples));
  if (episodes.empty())
    throw std::invalid_argument("quadcrl soiam learn: " + o.demo + " holds no episode of 3 samples or more to learn");
  const int delay = teacher_delay(episodes, o.teacher_delay_steps);
  const double start_s = monotonic_s();
  policy::soiam::DemonstrationLearned total;
  std::int64_t samples = 0;
  auto add = [&](const policy::soiam::DemonstrationLearned& l) {
    total.windows += l.windows;
    total.fine += l.fine;
  };
  if (!o.memory.empty()) {
    const ExclusiveLock writer = policy::soiam::lock_memory_file(o.memory);
    policy::soiam::DataPool pool = load_or_create_pool(o.memory, o.local);
    pool.set_teacher_delay(delay);
    for (const DemoEpisode& e : episodes) {
      add(pool.learn_demonstration(e.samples, e.plane));
      samples += static_cast<std::int64_t>(e.samples.size());
    }
    save_pool(o.memory, pool);
    std::printf("quadcrl soiam learn: %lld samples of %s → %d windows (%d also fine) into %s\n", static_cast<long long>(samples),
                o.demo.c_str(), total.windows, total.fine, o.memory.c_str());
    print_pool_sizes(pool);
  } else {
    SoiamClient client(o.socket.empty() ? default_soiamd_socket() : o.socket);
    for (const DemoEpisode& e : episodes) {
      add(learn_in_batches(client, e.samples, e.plane, delay));
      samples += static_cast<std::int64_t>(e.samples.size());
    }
    std::printf("quadcrl soiam learn: %lld samples of %s → %d windows (%d also fine) into soiamd\n",
                static_cast<long long>(samples), o.demo.c_str(), total.windows, total.fine);
  }
  const double seconds = monotonic_s() - start_s;
  std::printf("  %.3f s\n", seconds);
}

}  // namespace

void add_soiam_learn_command(CLI::App& soiam) {
  auto o = std::make_shared<LearnOptions>();
  CLI::App* learn =
      soiam.add_subcommand("learn", "Learn a recorded demonstration (quadcrl demo record) into soiamd or a memory file");
  learn->add_option("--demo", o->demo, "The demonstration CSV")->required()->check(CLI::ExistingFile);
  learn->add_option("--memory", o->memory, "Learn into this memory file instead of soiamd (created when missing)");
  learn->add_option("--socket", o->socket, "soiamd's socket (default: $SOIAMD_SOCKET, else the runtime directory's)");
  learn->add_option("--skip", o->skip, "Skip the first N samples")->check(CLI::Range(std::int64_t{0}, std::int64_t{1} << 40));
  learn->add_option("--max-samples", o->max_samples, "Learn at most N samples")
      ->check(CLI::Range(std::int64_t{3}, std::int64_t{1} << 40));
  learn
      ->add_option("--teacher-delay", o->teacher_delay_steps,
                   "The teacher's reaction delay in control steps (default: estimated from the demonstration); a pool that "
                   "undoes it pairs each command with the positions that many steps before")
      ->check(CLI::Range(0, policy::soiam::kMaxTeacherDelaySteps));
  add_soiam_memory_options(*learn, o->local);
  learn->callback([o] { run_learn(*o); });
}

}  // namespace quadcrl::daemon
