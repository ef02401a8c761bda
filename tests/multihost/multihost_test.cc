// fdp_ctl eval across three network-namespace hosts, each started from the same graph file
// (deploy/graphs/three_hosts.pbtxt) by its own fdp_launch: h1 the router, h2 four actors, h3
// four simulation workers, plus one extra `fdp_sim worker` on h1 so that losing h3 leaves a
// worker to reassign to. Multicast is blocked on the bridge, so discovery rests on the
// multi-interface profile's unicast peers. The results per seed must equal the in-process
// evaluation. No topic prefix (the graph sets none; the namespaces and the domain keep other
// tests out). Domain 119 (all Fast DDS; h3's link cut for 6 s mid-evaluation) and 152 (router
// and workers on Cyclone DDS, actors and fdp_ctl on Fast DDS).
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <condition_variable>
#include <filesystem>
#include <fstream>
#include <map>
#include <mutex>
#include <regex>
#include <set>
#include <sstream>
#include <thread>

#include "common/error.h"
#include "learner/sim_policy.h"
#include "policy/policy.h"
#include "sim_worker/evaluate.h"
#include "sim_worker/suite.h"
#include "tests/graph/eval_check.h"
#include "tests/graph/graph_harness.h"
#include "tests/multihost/netns.h"

namespace fdp::testing {
namespace {

using namespace std::chrono_literals;
using Clock = std::chrono::steady_clock;

// A child whose stdout is read on a thread into timestamped lines, so that nothing blocks on a
// full pipe and the test can wait for a line while it does other things.
class Watched {
 public:
  struct Line {
    Clock::time_point at;
    std::string text;
  };
  explicit Watched(const std::vector<std::string>& argv)
      : child_(argv), reader_([this] { read_loop(); }) {}
  ~Watched() {
    stop_ = true;
    reader_.join();
  }
  ChildProcess& child() { return child_; }
  // Waits until pred(lines) holds; false on timeout.
  bool wait(const std::function<bool(const std::vector<Line>&)>& pred,
            std::chrono::milliseconds timeout) {
    std::unique_lock<std::mutex> lock(mu_);
    return cv_.wait_for(lock, timeout, [&] { return pred(lines_); });
  }
  std::vector<Line> lines() {
    std::lock_guard<std::mutex> lock(mu_);
    return lines_;
  }
  // Stops it with `signal` and waits; SIGKILL if it takes longer than `grace`.
  void stop(int signal, std::chrono::milliseconds grace) {
    child_.kill(signal);
    if (!child_.wait(grace)) {
      child_.kill(SIGKILL);
      child_.wait(5s);
    }
  }

 private:
  void read_loop() {
    while (!stop_) {
      const auto before = Clock::now();
      auto line = child_.read_line(200ms);
      if (!line) {
        // End of file returns at once: do not spin.
        if (Clock::now() - before < 100ms) std::this_thread::sleep_for(100ms);
        continue;
      }
      std::lock_guard<std::mutex> lock(mu_);
      lines_.push_back({Clock::now(), *line});
      cv_.notify_all();
    }
  }
  ChildProcess child_;
  std::atomic<bool> stop_{false};
  std::mutex mu_;
  std::condition_variable cv_;
  std::vector<Line> lines_;
  std::thread reader_;
};

std::string read_text(const std::string& path) {
  std::ifstream in(path);
  if (!in) fail("cannot read {}", path);
  return std::string((std::istreambuf_iterator<char>(in)), {});
}

// The distinct lines of a child, for failure messages.
std::string summary(const std::vector<Watched::Line>& lines) {
  std::map<std::string, int> n;
  for (const auto& l : lines) ++n[l.text];
  std::string out;
  for (const auto& [text, count] : n) out += fmt::format("\n  {} (x{})", text, count);
  return out.empty() ? "nothing" : out;
}

struct Scenario {
  int domain = 119;
  bool mixed = false;  // router and workers on Cyclone DDS, actors and fdp_ctl on Fast DDS
  bool cut_h3 = false;
  uint64_t seed = 31;
};

void run_scenario(const Scenario& sc) {
  std::string why;
  auto hosts = NetnsHosts::create(3, &why);
  if (!hosts) GTEST_SKIP() << why;
  hosts->block_multicast();
  const auto t0 = Clock::now();
  const auto dir = std::filesystem::temp_directory_path() /
                   fmt::format("fdp_multihost_{}_{}", getpid(), sc.domain);
  std::filesystem::create_directories(dir);
  const auto ckpt = (dir / "k4.pb").string();
  write_test_checkpoint(ckpt, 4, 3);
  // With a cut, enough episodes that h3's workers are still busy when it lands: six episodes
  // on five workers all finished in the moment between seeing an h3 episode open and cutting
  // h3's link (the whole evaluation took 1.5 s; seen once in a full suite).
  const int episodes = sc.cut_h3 ? 20 : 6;

  // In process first, while the machine is quiet.
  const auto report = in_process_eval(ckpt, "reach", episodes, sc.seed);
  ASSERT_EQ(report.tasks.size(), 1u);

  // (Mixed vendors rely on the multi-interface Cyclone profile not using multicast when peers
  // are given: Fast DDS 2.9.1 aborts otherwise, see transport/participant.cc.)

  // Every host runs its share of the same graph.
  // The shipped graph on every host (its domain comes from FDP_DDS_DOMAIN); the mixed variant
  // puts the router and the workers on Cyclone DDS.
  const std::string graph = std::string(FDP_SOURCE_DIR) + "/deploy/graphs/three_hosts.pbtxt";
  std::vector<std::string> sets = {"--set", "checkpoint=" + ckpt};
  if (sc.mixed) {
    sets.insert(sets.end(),
                {"--set", "router_vendor=cyclonedds", "--set", "sim_vendor=cyclonedds"});
  }
  for (int h = 0; h < 3; ++h) {
    sets.push_back("--set");
    sets.push_back(fmt::format("h{}_addr={}", h + 1, hosts->address(h)));
  }
  std::vector<std::unique_ptr<Watched>> launchers;
  for (int h = 0; h < 3; ++h) {
    // The graph leaves the domain to FDP_DDS_DOMAIN.
    std::vector<std::string> argv = {"/usr/bin/env", "FDP_DDS_DOMAIN=" + std::to_string(sc.domain),
                                     FDP_LAUNCH_BIN, graph,
                                     "--host",       fmt::format("h{}", h + 1),
                                     "--grace-s",    "3"};
    argv.insert(argv.end(), sets.begin(), sets.end());
    launchers.push_back(std::make_unique<Watched>(hosts->exec_argv(h, argv)));
  }
  // DDS flags of a process on h1 (fdp_ctl, the extra worker, the listener).
  auto h1_flags = [&](const std::string& vendor) {
    std::vector<std::string> f = {"--dds",           vendor,
                                  "--domain",        std::to_string(sc.domain),
                                  "--dds-profile",   "multi-interface",
                                  "--dds-interface", hosts->address(0)};
    for (const auto& a : hosts->addresses()) {
      f.push_back("--dds-peer");
      f.push_back(a);
    }
    return f;
  };
  const std::string sim_vendor = sc.mixed ? "cyclonedds" : "fastdds";
  const std::string ctl_vendor = "fastdds";
  const std::string listener_vendor = sc.mixed ? "cyclonedds" : "fastdds";

  // h3's workers start once the router on h1 reports 4 live components from h2: their ready
  // lines prove discovery h1 <-> h2 <-> h3.
  static const std::regex ready_sim(R"(^\[sim\.\d+\] ready (\S+)$)");
  std::set<std::string> h3_workers;
  ASSERT_TRUE(launchers[2]->wait(
      [&](const auto& lines) {
        h3_workers.clear();
        std::smatch m;
        for (const auto& l : lines)
          if (std::regex_match(l.text, m, ready_sim)) h3_workers.insert(m[1]);
        return h3_workers.size() == 4;
      },
      75s))
      << "h3's 4 workers did not start (the router on h1 never reported 4 live actors from h2)";

  auto extra_argv = std::vector<std::string>{FDP_SIM_BIN, "worker"};
  for (const auto& f : h1_flags(sim_vendor)) extra_argv.push_back(f);
  Watched extra(hosts->exec_argv(0, extra_argv));
  std::string extra_id;
  ASSERT_TRUE(extra.wait(
      [&](const auto& lines) {
        for (const auto& l : lines)
          if (l.text.rfind("ready ", 0) == 0) extra_id = l.text.substr(6);
        return !extra_id.empty();
      },
      30s));

  auto listener_argv = std::vector<std::string>{FDP_LISTENER_BIN};
  for (const auto& f : h1_flags(listener_vendor)) listener_argv.push_back(f);
  Watched listener(hosts->exec_argv(0, listener_argv));
  auto heard_all_since = [&](Clock::time_point since, const std::set<std::string>& who) {
    return [&, since, who](const std::vector<Watched::Line>& lines) {
      std::set<std::string> heard;
      for (const auto& l : lines)
        if (l.at >= since && l.text.rfind("heartbeat ", 0) == 0) heard.insert(l.text.substr(10));
      for (const auto& w : who)
        if (!heard.count(w)) return false;
      return true;
    };
  };
  auto everyone = h3_workers;
  everyone.insert(extra_id);
  ASSERT_TRUE(listener.wait(heard_all_since(t0, everyone), 30s))
      << "h1 does not hear every worker's heartbeat; expected "
      << fmt::format("{}", fmt::join(everyone, ", "))
      << ", the listener printed: " << summary(listener.lines());

  const auto json = (dir / "eval.json").string();
  std::vector<std::string> ctl_argv = {FDP_CTL_BIN,
                                       "eval",
                                       "--tasks",
                                       "reach",
                                       "--episodes",
                                       std::to_string(episodes),
                                       "--seed",
                                       std::to_string(sc.seed),
                                       "--json",
                                       json,
                                       "--worker-timeout-ms",
                                       "2500"};
  for (const auto& f : h1_flags(ctl_vendor)) ctl_argv.push_back(f);
  ChildProcess ctl(hosts->exec_argv(0, ctl_argv));

  Clock::time_point restored;
  if (sc.cut_h3) {
    // Once the first result is in, cut h3 while one of its workers holds an episode: the
    // episodes run in near lock-step (the router batches them), so "right after the first
    // result" alone could find h3 idle.
    static const std::regex msg(R"(^(request|result) (\S+) \S+ (\d+) (\d+)$)");
    ASSERT_TRUE(listener.wait(
        [&](const auto& lines) {
          std::set<std::string> open;
          bool any_result = false;
          std::smatch m;
          for (const auto& l : lines) {
            if (!std::regex_match(l.text, m, msg)) continue;
            const std::string key = fmt::format("{} {} {}", m[2].str(), m[3].str(), m[4].str());
            if (m[1] == "request") {
              if (h3_workers.count(m[2])) open.insert(key);
            } else {
              any_result = true;
              open.erase(key);
            }
          }
          return any_result && !open.empty();
        },
        60s))
        << "no moment with a result heard and an episode running on h3";
    hosts->cut(2);
    std::this_thread::sleep_for(6s);
    hosts->restore(2);
    restored = Clock::now();
  }

  auto status = ctl.wait(90s);
  ASSERT_TRUE(status) << "fdp_ctl eval did not finish";
  ASSERT_TRUE(WIFEXITED(*status) && WEXITSTATUS(*status) == 0) << "fdp_ctl status " << *status;

  const std::string text = read_text(json);
  const auto check = expect_ctl_report_matches(text, report);
  if (sc.cut_h3) {
    EXPECT_GE(check.rerun, 1u) << "no episode of h3 was re-run: " << text;
    // After the restore, h1 hears each of h3's workers again.
    EXPECT_TRUE(listener.wait(heard_all_since(restored, h3_workers), 20s))
        << "h3's workers are not heard on h1 after the link came back";
  }

  listener.stop(SIGTERM, 5s);
  extra.stop(SIGTERM, 5s);
  for (auto& l : launchers) l->stop(SIGINT, 10s);  // fdp_launch stops its children
  std::filesystem::remove_all(dir);
}

TEST(multihost, three_hosts_fastdds_eval_survives_a_cut_link) {
  Scenario sc;
  sc.domain = 119;
  sc.cut_h3 = true;
  sc.seed = 31;
  run_scenario(sc);
}

TEST(multihost, three_hosts_mixed_vendors_eval_matches_in_process) {
  Scenario sc;
  sc.domain = 152;
  sc.mixed = true;
  sc.seed = 41;
  run_scenario(sc);
}

}  // namespace
}  // namespace fdp::testing
