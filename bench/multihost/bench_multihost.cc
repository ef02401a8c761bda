// fdp_bench_multihost: evaluation throughput of `fdp_ctl eval` (episodes per minute, task reach,
// the K=4 test checkpoint) with 1, 2 and 4 `fdp_sim worker`s on one host (loopback, fdp_router
// + 4 fdp_actor processes, all Fast DDS, domain 160), and across three network-namespace hosts
// (deploy/graphs/three_hosts.pbtxt: router on h1, actors on h2, 4 workers on h3, multi-interface
// profile with unicast peers, multicast blocked on the bridge; domain 161; needs root).
// Each figure is the median over --repeats evaluations, shown as a ratio against the 1-worker
// one-host baseline of the same run. Prints markdown; docs/bench_eval.md holds the latest output.
#include <sys/wait.h>
#include <unistd.h>
#include <CLI/CLI.hpp>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <regex>

#include "common/error.h"
#include "common/runtime_env.h"
#include "common/stats.h"
#include "tests/graph/graph_harness.h"
#include "tests/multihost/netns.h"

namespace {
using namespace fdp::testing;
using namespace std::chrono_literals;

struct Options {
  int episodes = 16;  // per evaluation
  int repeats = 5;
};

std::string read_text(const std::string& path) {
  std::ifstream in(path);
  if (!in) fdp::fail("cannot read {}", path);
  return std::string((std::istreambuf_iterator<char>(in)), {});
}

// One `fdp_ctl eval` (argv prefix `wrap`, e.g. `ip netns exec h1`); episodes per minute from the
// coordinator's own wall time (first assignment to last counted result).
double episodes_per_minute(const std::vector<std::string>& wrap,
                           const std::vector<std::string>& dds, const Options& o, uint64_t seed,
                           const std::string& json) {
  std::vector<std::string> argv = wrap;
  for (const auto& a : {std::string(FDP_CTL_BIN), std::string("eval"), std::string("--tasks"),
                        std::string("reach"), std::string("--episodes"), std::to_string(o.episodes),
                        std::string("--seed"), std::to_string(seed), std::string("--json"), json})
    argv.push_back(a);
  argv.insert(argv.end(), dds.begin(), dds.end());
  ChildProcess ctl(argv);
  auto status = ctl.wait(300s);
  if (!status || !WIFEXITED(*status) || WEXITSTATUS(*status) != 0)
    fdp::fail("fdp_ctl eval failed (status {})", status ? *status : -1);
  static const std::regex seconds(R"re("seconds": ([0-9.eE+-]+))re");
  std::smatch m;
  const auto text = read_text(json);
  if (!std::regex_search(text, m, seconds)) fdp::fail("no \"seconds\" in {}", json);
  return o.episodes * 60.0 / std::stod(m[1]);
}

// Repeats evaluations; the first one is a warm-up (workers load the task, routers batch sizes
// settle) and not counted.
double measure(const std::vector<std::string>& wrap, const std::vector<std::string>& dds,
               const Options& o, const std::string& json) {
  episodes_per_minute(wrap, dds, o, 1000, json);
  std::vector<double> rates;
  for (int r = 0; r < o.repeats; ++r)
    rates.push_back(episodes_per_minute(wrap, dds, o, 1000 + 100 * (r + 1), json));
  return fdp::stats::median(rates);
}

// Blocks until `child` prints a line starting with `prefix`.
void await_line(ChildProcess& child, const std::string& prefix, std::chrono::seconds timeout) {
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  while (std::chrono::steady_clock::now() < deadline) {
    auto line = child.read_line(1s);
    if (line && line->rfind(prefix, 0) == 0) return;
  }
  fdp::fail("no '{}' line within {} s", prefix, timeout.count());
}

}  // namespace

int main(int argc, char** argv) {
  fdp::runtime::prepare_process(argv, {1});
  CLI::App app{"fdp_bench_multihost: fdp_ctl eval throughput on one host and three hosts"};
  Options o;
  app.add_option("--episodes", o.episodes, "episodes per evaluation");
  app.add_option("--repeats", o.repeats, "evaluations per configuration (after one warm-up)");
  CLI11_PARSE(app, argc, argv);
  const auto dir =
      std::filesystem::temp_directory_path() / fmt::format("fdp_bench_multihost_{}", getpid());
  std::filesystem::create_directories(dir);
  const auto ckpt = (dir / "k4.pb").string();
  const auto json = (dir / "eval.json").string();
  write_test_checkpoint(ckpt, 4, 3);

  struct Row {
    std::string name;
    double rate = 0;
    std::string note;
  };
  std::vector<Row> rows;

  // One host, loopback.
  {
    GraphPlace place{160, fmt::format("be{}_", getpid()), tp::Vendor::kFastDds,
                     tp::Vendor::kFastDds};
    Graph g({FDP_ROUTER_BIN, FDP_ACTOR_BIN}, place, ckpt);
    g.start(4);
    GraphClient watcher(tp::Vendor::kFastDds, place.domain, place.prefix, "bench");
    if (!watcher.wait_live(4, 60s)) fdp::fail("the one-host router never saw 4 actors");
    const std::vector<std::string> dds = {"--dds",          "fastdds",
                                          "--domain",       std::to_string(place.domain),
                                          "--topic-prefix", place.prefix};
    std::vector<std::unique_ptr<ChildProcess>> workers;
    for (int n : {1, 2, 4}) {
      while (static_cast<int>(workers.size()) < n) {
        std::vector<std::string> w = {FDP_SIM_BIN, "worker"};
        w.insert(w.end(), dds.begin(), dds.end());
        workers.push_back(std::make_unique<ChildProcess>(w));
        await_line(*workers.back(), "ready ", 30s);
      }
      std::this_thread::sleep_for(1500ms);  // every heartbeat heard before the first eval
      rows.push_back({fmt::format("one host, {} worker{}", n, n > 1 ? "s" : ""),
                      measure({}, dds, o, json), "loopback"});
      std::fprintf(stderr, "%s: %.1f episodes/min\n", rows.back().name.c_str(), rows.back().rate);
    }
    for (auto& w : workers) {
      w->kill(SIGTERM);
      w->wait(10s);
    }
  }

  // Three namespace hosts.
  std::string why;
  auto hosts = NetnsHosts::create(3, &why);
  if (!hosts) {
    rows.push_back({"three hosts, 4 workers on h3", 0, "not measured: " + why});
  } else {
    hosts->block_multicast();
    std::vector<std::unique_ptr<ChildProcess>> launchers;
    for (int h = 0; h < 3; ++h) {
      std::vector<std::string> a = {
          "/usr/bin/env", "FDP_DDS_DOMAIN=161",
          FDP_LAUNCH_BIN, std::string(FDP_SOURCE_DIR) + "/deploy/graphs/three_hosts.pbtxt",
          "--host",       fmt::format("h{}", h + 1),
          "--grace-s",    "3",
          "--set",        "checkpoint=" + ckpt};
      for (int k = 0; k < 3; ++k) {
        a.push_back("--set");
        a.push_back(fmt::format("h{}_addr={}", k + 1, hosts->address(k)));
      }
      launchers.push_back(std::make_unique<ChildProcess>(hosts->exec_argv(h, a)));
    }
    // h3's launcher prints 4 "[sim.i] ready" lines once the router on h1 sees h2's 4 actors.
    for (int i = 0; i < 4; ++i) await_line(*launchers[2], "[sim.", 90s);
    std::this_thread::sleep_for(1500ms);
    std::vector<std::string> dds = {
        "--dds",         "fastdds",         "--domain",        "161",
        "--dds-profile", "multi-interface", "--dds-interface", hosts->address(0)};
    for (const auto& a : hosts->addresses()) {
      dds.push_back("--dds-peer");
      dds.push_back(a);
    }
    rows.push_back({"three hosts, 4 workers on h3", measure(hosts->exec_argv(0, {}), dds, o, json),
                    "netns + bridge, multi-interface"});
    std::fprintf(stderr, "%s: %.1f episodes/min\n", rows.back().name.c_str(), rows.back().rate);
    for (auto& l : launchers) {
      l->kill(SIGINT);  // fdp_launch stops its children
      if (!l->wait(20s)) l->kill(SIGKILL);
    }
  }

  std::printf("%d episodes per evaluation, median of %d evaluations after one warm-up.\n\n",
              o.episodes, o.repeats);
  std::printf("| configuration | episodes/min (median) | vs 1 worker, one host | notes |\n");
  std::printf("|---|---:|---:|---|\n");
  const double base = rows.front().rate;
  for (const auto& r : rows) {
    if (r.rate > 0)
      std::printf("| %s | %.1f | %.2fx | %s |\n", r.name.c_str(), r.rate, r.rate / base,
                  r.note.c_str());
    else
      std::printf("| %s | - | - | %s |\n", r.name.c_str(), r.note.c_str());
  }
  std::filesystem::remove_all(dir);
  return 0;
}
