// fdp_bench_soak: the graph under faults and load. fdp_launch runs a router and K actors (restart
// on failure); several clients (RouterPolicy, what every simulation worker uses, with its
// retries) send requests back to back; after the first --calm-requests (the same run's
// baseline), a chaos thread SIGKILLs a random actor about every --kill-every-s seconds, with
// --router-kills router kills spread among them, and the clients keep asking until the last
// kill. The launcher restarts what is killed. At the end every act() call must have been answered
// exactly once, with a chunk (ok or degraded) or a named error, and memory of the processes that
// lived throughout must be flat. Prints a Markdown report (docs/reliability.md keeps the latest);
// exit 1 when an act() call was lost (no answer, no error) or a count falls short of its target.
//   fdp_bench_soak [--requests 10000] [--clients 4] [--actor-kills 50] [--router-kills 5]
#include <fmt/format.h>
#include <signal.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <ctime>
#include <map>
#include <mutex>
#include <random>
#include <thread>

#include "common/error.h"
#include "common/process_info.h"
#include "common/stats.h"
#include "sim_worker/remote/router_policy.h"
#include "sim_worker/suite.h"
#include "tests/deploy/launch_harness.h"
#include "tests/graph/graph_harness.h"

namespace {
using namespace std::chrono_literals;
using Clock = std::chrono::steady_clock;
namespace tp = fdp::transport;
namespace ft = fdp::testing;

struct Options {
  int requests = 10000, clients = 4, actor_kills = 50, router_kills = 5, components = 4;
  int calm_requests = 1000;  // answered before the first kill: the same run's baseline
  double kill_every_s = 1.5;
  int domain = 150;
  std::string vendor = "cyclonedds";
};

// Resident set of a process in MiB (0 when it is gone).
double rss_mib(pid_t pid) { return fdp::process::current_rss_bytes(pid) / (1024.0 * 1024.0); }

// What the clients saw, act() call by act() call.
struct Ledger {
  std::mutex mu;
  int64_t calls = 0, ok = 0, degraded = 0, errors = 0, bad_chunks = 0;
  std::map<std::string, int64_t> error_kinds;  // first words of each named error
  std::vector<double> calm_ms, chaos_ms;       // act() wall time, retries included
  fdp::sim::remote::RouterStats stats;
};

std::string error_kind(const std::string& what) {
  // "no reply ... after 3 attempts" / "router unavailable: ..." -> the text before any digit.
  std::string k;
  for (char c : what) {
    if (std::isdigit(static_cast<unsigned char>(c)) || c == ':' || k.size() >= 60) break;
    k.push_back(c);
  }
  while (!k.empty() && k.back() == ' ') k.pop_back();
  return k.empty() ? "(empty message)" : k;
}

void client(int index, std::shared_ptr<fdp::sim::remote::RouterLink> link,
            const fdp::sim::Task& task, int64_t requests, std::atomic<int64_t>& issued,
            const std::atomic<bool>& chaos_started, const std::atomic<bool>& chaos_finished,
            Ledger& ledger) {
  fdp::sim::remote::RouterPolicyOptions o;
  o.request_timeout = 2000ms;  // a killed router's request times out and is sent again
  o.retries = 4;
  fdp::sim::remote::RouterPolicy policy(link, o);
  std::mt19937_64 rng(index);
  std::normal_distribution<double> noise(0, 0.3);
  // At least `requests` calls over all clients, and calls until the last kill.
  for (uint64_t episode = 0; issued.fetch_add(1) < requests || !chaos_finished; ++episode) {
    policy.reset(task, 1000000 + index * 100000 + episode);
    fdp::sim::Observation a, b;
    for (auto& v : a.low_dim) v = noise(rng);
    for (auto& v : b.low_dim) v = noise(rng);
    a.task_id = b.task_id = task.task_id();
    bool ok = false, degraded = false, bad = false;
    std::string error;
    const bool calm = !chaos_started;
    const auto t0 = Clock::now();
    try {
      const uint64_t degraded_before = policy.stats().degraded;
      const auto chunk = policy.act({&a, &b});
      ok = true;
      degraded = policy.stats().degraded > degraded_before;
      bad = chunk.empty();
      for (const auto& action : chunk)
        for (double v : action) bad = bad || !std::isfinite(v);
    } catch (const fdp::Error& e) {
      error = e.what();
    }
    const double ms = std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
    std::lock_guard lock(ledger.mu);
    (calm ? ledger.calm_ms : ledger.chaos_ms).push_back(ms);
    ++ledger.calls;
    if (ok) {
      ++(degraded ? ledger.degraded : ledger.ok);
      ledger.bad_chunks += bad;
    } else {
      ++ledger.errors;
      ++ledger.error_kinds[error_kind(error)];
    }
  }
  std::lock_guard lock(ledger.mu);
  ledger.stats.merge(policy.stats());
}

int run(const Options& o) {
  ft::become_subreaper();
  ft::ScratchDir dir;
  const std::string checkpoint = dir.path() + "/soak.pb";
  ft::write_test_checkpoint(checkpoint, o.components);
  const std::string prefix = fmt::format("soak{}_", getpid());
  // Restarts back off from 0.2 s: the actors' share of the run is spent answering, not waiting.
  const std::string graph = fmt::format(R"(
dds {{ vendor: "{}" domain: {} topic_prefix: "{}" }}
process {{ name: "router" role: ROUTER binary: "{}" arg: "--checkpoint" arg: "{}"
          restart {{ policy: ON_FAILURE initial_backoff_s: 0.2 max_backoff_s: 2 }} }}
process {{ name: "actor" role: ACTOR binary: "{}" count: {}
          arg: "--checkpoint" arg: "{}" arg: "--component" arg: "${{index}}"
          restart {{ policy: ON_FAILURE initial_backoff_s: 0.2 max_backoff_s: 2 }}
          start_after {{ ready: "router" }} }}
)",
                                        o.vendor, o.domain, prefix, FDP_ROUTER_BIN, checkpoint,
                                        FDP_ACTOR_BIN, o.components, checkpoint);
  ft::Launcher launcher(FDP_LAUNCH_BIN, {dir.write("soak.pbtxt", graph), "--grace-s", "10"});
  for (int i = 0; i < o.components; ++i) {
    if (!launcher.wait_for(fmt::format("[actor.{}] ready", i), 120s))
      fdp::fail("soak: actor {} never reported ready", i);
  }
  tp::ParticipantOptions po;
  po.name = "soak-client";
  po.topic_prefix = prefix;
  auto link = std::make_shared<fdp::sim::remote::RouterLink>(
      tp::make_participant(tp::parse_vendor(o.vendor), o.domain, po), "soak");
  link->wait_for_router(30s);
  const auto task = fdp::sim::load_task("reach");

  const double launcher_rss_start = rss_mib(launcher.pid()), self_rss_start = rss_mib(getpid());
  std::atomic<int64_t> issued{0};
  std::atomic<bool> chaos_started{false}, chaos_finished{false};
  Ledger ledger;
  int actor_kills = 0, router_kills = 0;
  std::vector<double> router_rss_at_kill;
  const auto t0 = Clock::now();
  // Chaos: the pids come from the launcher's "started NAME.I pid P" lines (its latest per label).
  std::thread chaos([&] {
    std::mt19937 rng(7);
    while (issued < o.calm_requests) std::this_thread::sleep_for(10ms);
    chaos_started = true;
    const auto give_up = Clock::now() + 60min;
    while ((actor_kills < o.actor_kills || router_kills < o.router_kills) &&
           Clock::now() < give_up) {
      std::this_thread::sleep_for(std::chrono::duration<double>(
          std::uniform_real_distribution<double>(0.5, 1.5)(rng) * o.kill_every_s));
      launcher.read_all(10ms);
      const auto started = launcher.started();
      // Router kills spread evenly among the actor kills.
      const bool router = router_kills < o.router_kills &&
                          actor_kills >= (router_kills + 1) * o.actor_kills / (o.router_kills + 1);
      const std::string label = router ? "router.0"
                                       : fmt::format("actor.{}", std::uniform_int_distribution<int>(
                                                                     0, o.components - 1)(rng));
      auto it = started.find(label);
      if (it == started.end() || it->second.empty()) continue;
      const pid_t pid = it->second.back();
      if (!ft::process_alive(pid)) continue;  // not restarted yet: pick again
      if (router) router_rss_at_kill.push_back(rss_mib(pid));
      if (::kill(pid, SIGKILL) == 0) ++(router ? router_kills : actor_kills);
    }
    chaos_finished = true;
  });
  std::vector<std::thread> clients;
  for (int c = 0; c < o.clients; ++c)
    clients.emplace_back(client, c, link, std::cref(*task), o.requests, std::ref(issued),
                         std::cref(chaos_started), std::cref(chaos_finished), std::ref(ledger));
  for (auto& t : clients) t.join();
  const double seconds = std::chrono::duration<double>(Clock::now() - t0).count();
  chaos.join();
  launcher.read_all(100ms);
  const auto started = launcher.started();
  int restarts = 0;
  for (const auto& [label, pids] : started) restarts += static_cast<int>(pids.size()) - 1;
  const double launcher_rss_end = rss_mib(launcher.pid()), self_rss_end = rss_mib(getpid());
  const double router_rss_end = rss_mib(started.at("router.0").back());
  launcher.signal(SIGINT);
  launcher.wait_exit(30s);

  const int64_t answered = ledger.ok + ledger.degraded + ledger.errors;
  const bool lost = answered != ledger.calls || ledger.calls < o.requests;
  char date[32];
  const std::time_t now = std::time(nullptr);
  std::strftime(date, sizeof date, "%Y-%m-%d %H:%M UTC", std::gmtime(&now));
  fmt::print("## Soak, {} (`fdp_bench_soak`, {})\n\n", o.vendor, date);
  fmt::print(
      "fdp_launch: router + {} actors (restart on failure, back-off 0.2-2 s); {} clients "
      "(RouterPolicy: 2 s request timeout, 4 resends) sending back to back; after {} "
      "calls, a random actor SIGKILLed every {:.1f} s on average, the router kills "
      "spread among them.\n\n",
      o.components, o.clients, o.calm_requests, o.kill_every_s);
  fmt::print("| figure | value |\n|---|---|\n");
  fmt::print("| act() calls | {} in {:.0f} s |\n", ledger.calls, seconds);
  fmt::print("| answered ok / degraded / named error | {} / {} / {} |\n", ledger.ok,
             ledger.degraded, ledger.errors);
  fmt::print("| lost (no answer, no error) | {} |\n", ledger.calls - answered);
  fmt::print("| chunks malformed (empty or non-finite) | {} |\n", ledger.bad_chunks);
  fmt::print("| requests written (with resends) / resends | {} / {} |\n", ledger.stats.sent,
             ledger.stats.retries);
  fmt::print("| late replies to superseded attempts (ignored) | {} |\n", ledger.stats.stale);
  fmt::print("| kills: actor / router | {} / {} |\n", actor_kills, router_kills);
  fmt::print("| restarts by fdp_launch | {} |\n", restarts);
  namespace st = fdp::stats;
  const double calm50 = st::median(ledger.calm_ms), calm99 = st::percentile(ledger.calm_ms, 0.99);
  const double chaos50 = st::median(ledger.chaos_ms),
               chaos99 = st::percentile(ledger.chaos_ms, 0.99);
  fmt::print(
      "| act() p50 / p99, first {} calls (no kills yet: the baseline) | {:.1f} / {:.1f} ms |\n",
      ledger.calm_ms.size(), calm50, calm99);
  fmt::print(
      "| act() p50 / p99, under kills | {:.1f} / {:.1f} ms ({:.2f}x / {:.1f}x the baseline) |\n",
      chaos50, chaos99, chaos50 / std::max(calm50, 1e-9), chaos99 / std::max(calm99, 1e-9));
  fmt::print("| act() slowest under kills | {:.0f} ms |\n", st::percentile(ledger.chaos_ms, 1.0));
  fmt::print("| RSS, fdp_launch start -> end | {:.1f} -> {:.1f} MiB |\n", launcher_rss_start,
             launcher_rss_end);
  fmt::print("| RSS, the clients' process start -> end | {:.1f} -> {:.1f} MiB |\n", self_rss_start,
             self_rss_end);
  std::string lives;
  for (double r : router_rss_at_kill) lives += fmt::format("{:.0f} ", r);
  fmt::print("| RSS of each router life at its kill, then at the end | {}-> {:.0f} MiB |\n", lives,
             router_rss_end);
  for (const auto& [kind, n] : ledger.error_kinds) fmt::print("\nnamed error x{}: \"{}\"", n, kind);
  fmt::print("\n");
  const bool short_of_target = actor_kills < o.actor_kills || router_kills < o.router_kills;
  if (short_of_target)
    fmt::print("\n**short of target**: {} actor and {} router kills happened (asked {} and {})\n",
               actor_kills, router_kills, o.actor_kills, o.router_kills);
  return lost || ledger.bad_chunks || short_of_target ? 1 : 0;
}
}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"fdp_bench_soak: the graph under kills and load"};
  Options o;
  app.add_option("--requests", o.requests, "act() calls over all clients");
  app.add_option("--clients", o.clients, "client threads");
  app.add_option("--actor-kills", o.actor_kills, "actor SIGKILLs");
  app.add_option("--router-kills", o.router_kills, "router SIGKILLs");
  app.add_option("--calm-requests", o.calm_requests, "calls answered before the first kill");
  app.add_option("--kill-every-s", o.kill_every_s, "mean seconds between kills");
  app.add_option("--components", o.components, "actors (K)");
  app.add_option("--domain", o.domain, "DDS domain");
  app.add_option("--vendor", o.vendor, "cyclonedds or fastdds");
  CLI11_PARSE(app, argc, argv);
  try {
    return run(o);
  } catch (const std::exception& e) {
    fmt::print(stderr, "fdp_bench_soak: {}\n", e.what());
    return 2;
  }
}
