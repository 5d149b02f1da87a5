// Runs a crash scenario in a fresh process: this test program re-executed (a "threadsafe"
// death test), not merely forked. A crash point reads QUADCRL_CRASH_AT once per process and a
// forked child inherits what its parent read, so once the test program passed any crash
// point (an earlier test did), its forks could no longer be armed; a fresh process and the
// children it forks before passing one can. The scenario returns "" or what went wrong,
// which the failure shows.
#pragma once

#include <unistd.h>

#include <cstdio>
#include <functional>
#include <string>

#include <gtest/gtest.h>

namespace quadcrl::testing {

[[noreturn]] inline void exit_reporting(const std::string& failures) {
  std::fputs(failures.c_str(), stderr);
  std::fflush(nullptr);
  ::_exit(failures.empty() ? 0 : 1);
}

inline void expect_in_fresh_process(const std::function<std::string()>& scenario) {
  GTEST_FLAG_SET(death_test_style, "threadsafe");
  EXPECT_EXIT(exit_reporting(scenario()), ::testing::ExitedWithCode(0), "^$");
}

// Collects the failed expectations of a scenario as lines of text.
class Failures {
 public:
  void expect(bool ok, const std::string& what) {
    if (!ok) text_ += what + "\n";
  }
  const std::string& text() const { return text_; }

 private:
  std::string text_;
};

}  // namespace quadcrl::testing
