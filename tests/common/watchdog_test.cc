// The test watchdog (tests/support/watchdog.h) run for real: fdp_watchdog_probe, a test binary
// on the same test_main, is started with FDP_TEST_WATCHDOG_S and its output read back.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <regex>
#include <string>
#include <thread>

#include "common/process_info.h"

#ifndef FDP_WATCHDOG_PROBE
#error "FDP_WATCHDOG_PROBE must name the probe binary"
#endif

namespace {

struct ProbeRun {
  int status = -1;     // wait status
  std::string output;  // stdout and stderr
  double seconds = 0;
};

ProbeRun run_probe(const std::string& test, const std::string& watchdog) {
  // exec: the shell becomes the probe, so pclose returns the probe's own wait status.
  const std::string cmd = "FDP_TEST_WATCHDOG_S='" + watchdog +
                          "' exec " FDP_WATCHDOG_PROBE " --gtest_filter=probe." + test + " 2>&1";
  ProbeRun r;
  const auto start = std::chrono::steady_clock::now();
  FILE* p = ::popen(cmd.c_str(), "r");
  if (p == nullptr) return r;
  char buf[4096];
  for (size_t n; (n = std::fread(buf, 1, sizeof buf, p)) > 0;) r.output.append(buf, n);
  r.status = ::pclose(p);
  r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return r;
}

bool has(const std::string& text, const std::string& pattern) {
  return std::regex_search(text, std::regex(pattern));
}

TEST(watchdog, a_hung_test_prints_every_threads_stack_and_its_children_then_aborts) {
  const ProbeRun r = run_probe("hangs", "1.5");
  ASSERT_TRUE(WIFSIGNALED(r.status)) << "status " << r.status << "\n" << r.output;
  EXPECT_EQ(WTERMSIG(r.status), SIGABRT) << r.output;
  EXPECT_LT(r.seconds, 15) << "it waited for the probe's 20 s waits to end";
  EXPECT_TRUE(has(r.output, "watchdog: test probe\\.hangs still running after 1\\.5 s"))
      << r.output;
  // The test's own thread, a worker and a thread that blocks signals, each named.
  EXPECT_TRUE(has(r.output, "\\(fdp_probe_main_waits\\+0x")) << r.output;
  EXPECT_TRUE(has(r.output, "watchdog: thread [0-9]+ \\(probe-worker\\):\n[^\n]*\n")) << r.output;
  EXPECT_TRUE(has(r.output, "\\(fdp_probe_worker_waits\\+0x")) << r.output;
  EXPECT_TRUE(has(r.output,
                  "watchdog: thread [0-9]+ \\(probe-masked\\):\n  \\(no stack: the "
                  "thread blocks signals or is gone; wait channel [a-z_]+"))
      << r.output;
  std::smatch child;
  ASSERT_TRUE(std::regex_search(
      r.output, child,
      std::regex("watchdog: child ([0-9]+), state S, wait channel [a-z_]+: sleep 20")))
      << r.output;
  EXPECT_TRUE(has(r.output, "watchdog: killed 1 child process\\(es\\); aborting")) << r.output;
  // The child was killed, not left to run out its 20 s: gone, or a zombie of whoever reaps it.
  auto state = [&] { return fdp::process::state_of(std::stoi(child[1].str())).state; };
  auto ended = [](char c) { return c == '\0' || c == 'Z' || c == 'X'; };
  for (int i = 0; i < 50 && !ended(state()); ++i)
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  EXPECT_TRUE(ended(state())) << "the probe's child " << child[1] << " still runs: " << state();
  EXPECT_FALSE(has(r.output, "did not fire")) << r.output;
}

TEST(watchdog, a_test_that_ends_in_time_is_left_alone_and_exits_at_once) {
  const ProbeRun r = run_probe("passes", "30");
  ASSERT_TRUE(WIFEXITED(r.status)) << "status " << r.status << "\n" << r.output;
  EXPECT_EQ(WEXITSTATUS(r.status), 0) << r.output;
  EXPECT_FALSE(has(r.output, "watchdog")) << r.output;
  EXPECT_LT(r.seconds, 10) << "the process waited for its watchdog's 30 s";
}

TEST(watchdog, a_malformed_setting_is_refused_by_name) {
  const ProbeRun r = run_probe("passes", "5x");
  ASSERT_TRUE(WIFEXITED(r.status)) << "status " << r.status << "\n" << r.output;
  EXPECT_EQ(WEXITSTATUS(r.status), 2) << r.output;
  EXPECT_TRUE(has(r.output, "FDP_TEST_WATCHDOG_S=\"5x\" is not a number of seconds > 0"))
      << r.output;
}

TEST(watchdog, ctest_arms_it_below_this_tests_timeout) {
  const char* v = std::getenv("FDP_TEST_WATCHDOG_S");
  ASSERT_NE(v, nullptr) << "fdp_test did not set FDP_TEST_WATCHDOG_S (run under ctest)";
  EXPECT_EQ(std::string(v), FDP_WATCHDOG_EXPECTED);
}

}  // namespace
