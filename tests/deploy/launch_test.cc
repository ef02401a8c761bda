// fdp_launch with real child processes: shell scripts stand in for the fdp binaries, so what is
// tested is the launcher (restarts, gates, shutdown, exit codes), quickly and deterministically.
#include <gtest/gtest.h>
#include <signal.h>

#include <algorithm>
#include <random>
#include <thread>

#include "tests/deploy/launch_harness.h"
#include "transport/participant.h"

namespace ft = fdp::testing;
using std::chrono::milliseconds;
using std::chrono::seconds;

namespace {

class LaunchTest : public ::testing::Test {
 protected:
  void SetUp() override { ft::become_subreaper(); }

  // A process block running `script` with /bin/sh -c; `extra` goes inside the block.
  static std::string sh(const std::string& name, const std::string& script,
                        const std::string& extra = "") {
    std::string quoted;
    for (char c : script) {
      if (c == '"' || c == '\\') quoted += '\\';
      quoted += c;
    }
    return "process { name: \"" + name + "\" role: OTHER binary: \"/bin/sh\" arg: \"-c\" arg: \"" +
           quoted + "\" " + extra + " }\n";
  }

  std::unique_ptr<ft::Launcher> launch(const std::string& graph,
                                       std::vector<std::string> extra = {}) {
    const std::string path = dir_.write("graph.pbtxt", graph);
    extra.insert(extra.begin(), path);
    return std::make_unique<ft::Launcher>(FDP_LAUNCH_BIN, extra);
  }

  // Nanosecond timestamps a script appended with `date +%s%N >> FILE`.
  std::vector<int64_t> stamps(const std::string& file) {
    std::vector<int64_t> out;
    for (const auto& l : ft::read_lines(dir_.path() + "/" + file)) out.push_back(std::stoll(l));
    return out;
  }

  // Polls until `pid` is gone (reaped: this process is a subreaper); false after `timeout`.
  static bool wait_gone(pid_t pid, std::chrono::milliseconds timeout) {
    const auto deadline = std::chrono::steady_clock::now() + timeout;
    while (ft::process_alive(pid)) {
      if (std::chrono::steady_clock::now() >= deadline) return false;
      std::this_thread::sleep_for(milliseconds(20));
    }
    return true;
  }

  static size_t index_of(const std::vector<std::string>& lines, const std::string& prefix) {
    for (size_t i = 0; i < lines.size(); ++i) {
      if (lines[i].rfind(prefix, 0) == 0) return i;
    }
    return lines.size();
  }

  ft::ScratchDir dir_;
};

// The processes it starts find OpenBLAS's variables set, so none re-executes itself to set
// them (common/runtime_env.h); a value the user set is passed on unchanged.
TEST_F(LaunchTest, ChildrenInheritTheBlasEnvironment) {
  const char* saved = std::getenv("OPENBLAS_NUM_THREADS");
  const std::string restore = saved ? saved : "";
  unsetenv("OPENBLAS_NUM_THREADS");
  auto l = launch(sh("p", "echo blas=$$OPENBLAS_NUM_THREADS; exec sleep 30"));
  ASSERT_TRUE(l->wait_for("[p.0] blas=1", seconds(20)));
  l->signal(SIGINT);
  EXPECT_EQ(l->wait_exit(seconds(20)), 0);
  setenv("OPENBLAS_NUM_THREADS", "3", 1);
  auto kept = launch(sh("q", "echo blas=$$OPENBLAS_NUM_THREADS; exec sleep 30"));
  ASSERT_TRUE(kept->wait_for("[q.0] blas=3", seconds(20)));
  kept->signal(SIGINT);
  EXPECT_EQ(kept->wait_exit(seconds(20)), 0);
  if (saved)
    setenv("OPENBLAS_NUM_THREADS", restore.c_str(), 1);
  else
    unsetenv("OPENBLAS_NUM_THREADS");
}

TEST_F(LaunchTest, NeverRestartKeepsTheOthersRunning) {
  auto l = launch(sh("crash", "exit 3") + sh("steady", "exec sleep 30"));
  ASSERT_TRUE(l->wait_for("exited crash.0", seconds(20)));
  EXPECT_NE(l->lines().back().find("status 3"), std::string::npos) << l->lines().back();
  const auto started = l->started();
  ASSERT_EQ(started.at("steady.0").size(), 1u);
  EXPECT_TRUE(ft::process_alive(started.at("steady.0")[0]));
  l->signal(SIGINT);
  EXPECT_EQ(l->wait_exit(seconds(20)), 0);
  EXPECT_TRUE(wait_gone(started.at("steady.0")[0], seconds(10)));
  // The launcher's whole output: crash.0 never restarted in its lifetime.
  l->read_all(seconds(10));
  EXPECT_EQ(l->started().at("crash.0").size(), 1u);
  EXPECT_EQ(l->started().at("steady.0").size(), 1u);
}

TEST_F(LaunchTest, OnFailureBacksOffExponentiallyUpToMaxRestarts) {
  const std::string stamp = "date +%s%N >> " + dir_.path() + "/";
  auto l = launch(sh("flaky", stamp + "flaky; exit 1",
                     "restart { policy: ON_FAILURE initial_backoff_s: 0.2 multiplier: 2 "
                     "max_backoff_s: 5 max_restarts: 3 }") +
                  sh("fine", stamp + "fine; exit 0", "restart { policy: ON_FAILURE }"));
  // Nothing is left to run once flaky gives up: the launcher exits 1 (flaky failed).
  EXPECT_EQ(l->wait_exit(seconds(30)), 1);
  l->read_all(seconds(10));  // to the end of the output
  const auto started = l->started();
  EXPECT_EQ(started.at("flaky.0").size(), 4u);  // the first run and 3 restarts
  EXPECT_EQ(started.at("fine.0").size(), 1u);   // exit 0: not restarted
  const auto t = stamps("flaky");
  ASSERT_EQ(t.size(), 4u);
  // Each restart waits at least its backoff, 0.2 s doubling. No upper bound: a busy machine may
  // start a shell late, and the lower bounds already tell exponential from constant backoff.
  const int64_t min_ms[] = {200, 400, 800};
  for (size_t i = 1; i < t.size(); ++i) {
    EXPECT_GE((t[i] - t[i - 1]) / 1000000, min_ms[i - 1]) << "restart " << i;
  }
}

TEST_F(LaunchTest, AlwaysRestartsCleanExitsToo) {
  auto l = launch(sh("job", "echo run; exit 0",
                     "restart { policy: ALWAYS initial_backoff_s: 0.05 max_restarts: 2 }"));
  EXPECT_EQ(l->wait_exit(seconds(30)), 0);
  l->read_all(seconds(10));  // to the end of the output
  EXPECT_EQ(l->started().at("job.0").size(), 3u);
  EXPECT_EQ(std::count(l->lines().begin(), l->lines().end(), "[job.0] run"), 3);
}

TEST_F(LaunchTest, GatedProcessStartsAfterReadyAndExited) {
  const std::string stamp = "date +%s%N >> " + dir_.path() + "/";
  auto l = launch(
      sh("dep", "sleep 0.4; " + stamp + "dep; echo ready dep${index}; exec sleep 30", "count: 2") +
      sh("prep", "sleep 0.2; exit 0") +
      sh("gated", stamp + "gated; echo up; exec sleep 30",
         R"(start_after { ready: "dep" exited: "prep" })"));
  ASSERT_TRUE(l->wait_for("launched 4 processes", seconds(20)));
  ASSERT_TRUE(l->wait_for("[gated.0] up", seconds(20)));
  const auto& lines = l->lines();
  const size_t gated = index_of(lines, "started gated.0");
  ASSERT_LT(gated, lines.size());
  EXPECT_LT(index_of(lines, "[dep.0] ready dep0"), gated);
  EXPECT_LT(index_of(lines, "[dep.1] ready dep1"), gated);
  EXPECT_LT(index_of(lines, "exited prep.0"), gated);
  const auto dep = stamps("dep"), g = stamps("gated");
  ASSERT_EQ(dep.size(), 2u);
  ASSERT_EQ(g.size(), 1u);
  EXPECT_GT(g[0], std::max(dep[0], dep[1]));
  l->signal(SIGTERM);
  EXPECT_EQ(l->wait_exit(seconds(20)), 0);
}

TEST_F(LaunchTest, SigintLeavesNoProcessBehind) {
  auto l = launch(sh("plain", "exec sleep 30", "count: 2") +
                      sh("stubborn", "trap '' TERM; echo armed; while true; do sleep 0.05; done") +
                      sh("parent", "sleep 30 & echo child $$!; wait"),
                  {"--grace-s", "0.5"});
  ASSERT_TRUE(l->wait_for("launched 4 processes", seconds(20)));
  ASSERT_TRUE(l->wait_for("[stubborn.0] armed", seconds(20)));
  std::vector<pid_t> pids = l->all_pids();
  const auto child = l->wait_for("[parent.0] child ", seconds(20));
  ASSERT_TRUE(child) << "no grandchild pid";
  pids.push_back(std::stoi(child->substr(std::string("[parent.0] child ").size())));
  ASSERT_EQ(pids.size(), 5u);
  for (pid_t p : pids) EXPECT_TRUE(ft::process_alive(p)) << p;
  const auto t0 = std::chrono::steady_clock::now();
  l->signal(SIGINT);
  EXPECT_EQ(l->wait_exit(seconds(20)), 0);
  const auto took = std::chrono::steady_clock::now() - t0;
  EXPECT_GE(took, milliseconds(500));  // the stubborn one needed the SIGKILL after the grace
  for (pid_t p : pids) EXPECT_TRUE(wait_gone(p, seconds(10))) << "awaited the end of " << p;
  l->read_all(seconds(10));  // to the end of the output
  EXPECT_NE(index_of(l->lines(), "exited stubborn.0"), l->lines().size());
}

TEST_F(LaunchTest, KilledLauncherTakesItsChildrenAlong) {
  auto l = launch(sh("plain", "exec sleep 30", "count: 2"));
  ASSERT_TRUE(l->wait_for("launched 2 processes", seconds(20)));
  const auto pids = l->all_pids();
  ASSERT_EQ(pids.size(), 2u);
  l->signal(SIGKILL);
  l->wait_exit(seconds(20));
  for (pid_t p : pids) EXPECT_TRUE(wait_gone(p, seconds(10))) << p;  // PR_SET_PDEATHSIG
}

TEST_F(LaunchTest, ExitWithReturnsTheJobsStatus) {
  auto l = launch(sh("server", "exec sleep 30") + sh("eval", "sleep 0.2; exit 7") +
                  "exit_with: \"eval\"\n");
  EXPECT_EQ(l->wait_exit(seconds(30)), 7);
  l->read_all(seconds(10));  // to the end of the output
  EXPECT_TRUE(wait_gone(l->started().at("server.0")[0], seconds(10)));
}

TEST_F(LaunchTest, DryRunPrintsThisHostsCommandLines) {
  auto l = launch(
      "parameter { name: \"n\" value: \"3\" }\n"
      "process { name: \"a\" role: OTHER binary: \"/bin/echo\" arg: \"x${index}\" "
      "arg: \"${n}\" count: 2 env { name: \"E\" value: \"v w\" } }\n"
      "process { name: \"b\" role: ACTOR binary: \"/bin/true\" host: \"far\" "
      "dds { vendor: \"cyclonedds\" domain: 4 } }\n",
      {"--dry-run", "--host", "near", "--set", "n=5"});
  EXPECT_EQ(l->wait_exit(seconds(20)), 0);
  l->read_all(seconds(10));  // to the end of the output
  EXPECT_EQ(l->lines(),
            (std::vector<std::string>{"a.0: E='v w' /bin/echo x0 5", "a.1: E='v w' /bin/echo x1 5",
                                      "# b.0 runs on host far"}));
  auto far = launch(
      "process { name: \"b\" role: ACTOR binary: \"/bin/true\" host: \"far\" "
      "dds { vendor: \"cyclonedds\" domain: 4 } }\n",
      {"--dry-run", "--host", "far"});
  EXPECT_EQ(far->wait_exit(seconds(20)), 0);
  far->read_all(seconds(10));
  EXPECT_EQ(far->lines(), std::vector<std::string>{"b.0: /bin/true --dds cyclonedds --domain 4"});
}

TEST_F(LaunchTest, BadGraphExitsTwo) {
  auto l = launch("process { name: \"a\" role: OTHER binary: \"/bin/true\" count: -1 }\n");
  EXPECT_EQ(l->wait_exit(seconds(20)), 2);
  auto missing = launch("process { name: \"a\" role: OTHER binary: \"/no/such/binary\" }\n");
  EXPECT_EQ(missing->wait_exit(seconds(20)), 2);
}

// The live_components gate over real DDS: this test plays the router's statistics.
TEST_F(LaunchTest, LiveComponentsGateWaitsForTheRoutersStatistics) {
  namespace tp = fdp::transport;
  std::random_device rd;
  const int domain = 100 + static_cast<int>(rd() % 100);
  const std::string prefix = "launch" + std::to_string(rd() % 1000000) + "_";
  const std::string dds = "dds { vendor: \"cyclonedds\" domain: " + std::to_string(domain) +
                          " topic_prefix: \"" + prefix + "\" }\n";
  auto l = launch(dds + sh("sim", "echo go; exec sleep 30",
                           "start_after { live_components: 2 timeout_s: 20 }"));
  tp::ParticipantOptions o;
  o.name = "fake-router";
  o.topic_prefix = prefix;
  auto p = tp::make_participant(tp::Vendor::kCycloneDds, domain, o);
  auto w = p->create_writer<tp::Statistics>();
  ASSERT_TRUE(w.wait_for_matched(1, seconds(20)));
  const auto publish = [&](const std::string& source, double live) {
    tp::Statistics s;
    s.source_id = source;
    s.names = {"requests", "live_components"};
    s.values = {0, live};
    w.write(s);
  };
  // Like a router, publish again and again: the launcher's reader may match our writer after the
  // first samples went out (volatile). Reports that must not open the gate, for a second:
  for (int i = 0; i < 10; ++i) {
    publish("router-h-1", 1);  // not enough
    publish("actor0-h-2", 5);  // not a router
    EXPECT_FALSE(l->wait_for("started sim.0", milliseconds(100)));
  }
  // Then the report that opens it, until it does.
  std::optional<std::string> started;
  for (int i = 0; i < 200 && !started; ++i) {
    publish("router-h-1", 2);
    started = l->wait_for("started sim.0", milliseconds(100));
  }
  EXPECT_TRUE(started) << "awaited sim.0's start for 20 s of router reports of 2 live components";
  l->signal(SIGINT);
  EXPECT_EQ(l->wait_exit(seconds(20)), 0);
}

TEST_F(LaunchTest, GateTimeoutFailsTheLaunch) {
  auto l = launch(sh("server", "exec sleep 30") +
                  sh("never", "exit 0", R"(start_after { ready: "server" timeout_s: 0.3 })"));
  EXPECT_EQ(l->wait_exit(seconds(20)), 1);
  l->read_all(seconds(10));  // to the end of the output
  EXPECT_TRUE(wait_gone(l->started().at("server.0")[0], seconds(10)));
  EXPECT_EQ(l->started().count("never.0"), 0u);
}

}  // namespace
