// fdp_bench_graph: the distributed graph (fdp_router + 4 fdp_actor processes over DDS) against
// the in-process policy, on every vendor mix, in one run:
//   1. latency at batch 1, K=4, 10 DDIM steps: distributed vs in-process act() (target <= 1.3x);
//   2. messaging per denoising step, router -> 4 actors -> router, with near-zero compute (a
//      width-8 checkpoint; target <= 150 us median), beside a plain round trip to one actor;
//   3. throughput with 8 concurrent clients: batched router vs one request at a time
//      (target >= 4x);
//   4. peak resident memory of the router and actors while serving;
//   and each of these for Cyclone and Fast DDS in secure mode (DDS-Security: authenticated,
//   access-controlled, AES-GCM on every topic; PKI from deploy/security/make_pki.sh);
//   optional sections: a U-Net graph (--unet), latency under evaluation load (--eval-load) and
//   top-2 of K=4 against all four, in process and distributed (--topk), one core per process by
//   pinning (--pinned: what the per-step and U-Net figures would be with a core each); and
//   --profile FILE, which only records a system-wide perf profile of the messaging cell
//   (bench/graph/profile.sh).
// Domains 135-155. Prints markdown; docs/bench_graph.md holds the latest output.
#include <dirent.h>
#include <fmt/format.h>
#include <sched.h>
#include <signal.h>
#include <sys/resource.h>
#include <torch/torch.h>
#include <unistd.h>
#include <CLI/CLI.hpp>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <condition_variable>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <random>
#include <sstream>
#include <thread>

#include "common/runtime_env.h"
#include "common/stats.h"
#include "learner/parameter_publisher.h"
#include "learner/plots.h"
#include "policy/config.h"
#include "policy/policy.h"
#include "policy/single_component.h"
#include "tests/graph/graph_harness.h"
#include "tests/transport/child_process.h"
#include "tests/transport/pki.h"

namespace {
using namespace fdp::testing;
using namespace std::chrono_literals;
using Clock = std::chrono::steady_clock;
using tp::Vendor;

struct Mix {
  std::string key, name;
  Vendor router, actors;
  bool secure = false;
  bool shm = false;  // Fast DDS's shared-memory transport beside UDP (--dds-shm)
};

double us_since(Clock::time_point t) {
  return std::chrono::duration<double, std::micro>(Clock::now() - t).count();
}

std::string load_average() {
  std::ifstream in("/proc/loadavg");
  std::string a, b, c;
  in >> a >> b >> c;
  return a + " " + b + " " + c;
}

struct Options {
  int iterations = 200;
  double throughput_seconds = 5;
  int clients = 8;
  std::string only, plot, profile, ab_router;
  double profile_seconds = 10;
  int ab_pairs = 5;
  bool unet = false;       // the U-Net graph section
  bool eval_load = false;  // the latency-under-evaluation-load section
  bool arrivals = false;   // the unsynchronised-arrivals section
  int arrival_clients = 8;
  double arrival_think_ms = 5, arrival_seconds = 5;
  bool topk = false;                              // the top-k section
  bool pinned = false;                            // the one-core-per-process section
  std::vector<int> worker_nice{0};                // eval-load: the workers' niceness per arm
  std::vector<std::string> eval_routers{"join"};  // eval-load: router modes per arm
  int eval_blocks = 3;
};

struct Row {
  std::string mix;
  double inproc = 0, dist = 0;               // latency medians, us
  double step = 0, step90 = 0, rtt = 0;      // messaging, us
  double compute = 0, compute_tiny = 0;      // actor compute per step (slowest actor's median), us
  double tput_batched = 0, tput_single = 0;  // replies/s
  double batch_p50 = 0;
  double router_rss = 0, actor_rss = 0;            // MB, peak
  double publish_ms = 0, apply_ms = 0;             // one full parameter version (median of repeats)
  std::vector<double> inproc_us, dist_us, rtt_us;  // every sample, for the distribution plots
};

// Time to publish one full parameter version (4 components + encoder + router, as the learner
// does) and until every actor announces it, while a client keeps requests flowing (actors
// switch versions between requests). Medians over `repeats`.
void publish_and_apply(Row& row, GraphClient& client, const std::string& checkpoint,
                       const GraphPlace& place, tp::Vendor vendor, int repeats) {
  tp::ParticipantOptions po;
  po.topic_prefix = place.prefix;
  auto p = tp::make_participant(vendor, place.domain, po);
  fdp::learner::ParameterPublisher publisher(p);
  std::mutex mutex;
  std::condition_variable cv;
  std::map<uint32_t, uint64_t> announced;
  tp::ReaderCallbacks<tp::ComponentAnnouncement> cb;
  cb.on_data = [&](const tp::ComponentAnnouncement& a, const tp::SampleInfo& info) {
    if (!info.valid_data) return;
    {
      std::lock_guard<std::mutex> lock(mutex);
      announced[a.component_index] = a.parameter_version;
    }
    cv.notify_all();
  };
  auto announcements = p->create_reader<tp::ComponentAnnouncement>(cb);
  publisher.wait_for_subscribers(5, 20s);
  std::this_thread::sleep_for(300ms);
  auto policy = fdp::policy::Policy::load(checkpoint);
  RequestStream stream(client);
  fdp::RecentSamples publish, apply;
  for (int r = 0; r < repeats; ++r) {
    const uint64_t version = 100000 + r;
    const auto t0 = Clock::now();
    for (const auto& name : policy.module_names()) {
      auto m = policy.inference_module(name);
      m.param_version = version;
      publisher.send(m);
    }
    publish.add(us_since(t0) / 1000);
    std::unique_lock<std::mutex> lock(mutex);
    const bool all = cv.wait_for(lock, 10s, [&] {
      for (uint32_t i = 0; i < 4; ++i) {
        if (announced[i] != version) return false;
      }
      return true;
    });
    if (all) apply.add(us_since(t0) / 1000);
    lock.unlock();
    std::this_thread::sleep_for(200ms);
  }
  stream.finish();
  row.publish_ms = publish.percentile(0.5);
  row.apply_ms = apply.percentile(0.5);
}

// The bench's observation i as act() takes it ([1, 2, 22]).
fdp::policy::Observation local_observation(const std::vector<float>& obs) {
  fdp::policy::Observation ob;
  ob.low_dim = torch::tensor(obs).reshape({1, 2, 22});
  return ob;
}

// One distributed request's latency (us), or nullopt (logged) if it was not answered in full.
std::optional<double> timed_request(GraphClient& client, const std::vector<float>& obs, int i,
                                    uint32_t top_k = 0) {
  const auto t0 = Clock::now();
  auto r = client.act(obs, {2, 22}, i, top_k);
  if (!r || r->status != tp::Status::kOk || r->degraded) {
    std::fprintf(stderr, "request %d (top-k %u) failed: %s\n", i, top_k,
                 r ? r->error.c_str() : "timeout");
    return std::nullopt;
  }
  return us_since(t0);
}

// Latency: alternating blocks of in-process and distributed requests on the same inputs.
void latency(Row& row, GraphClient& client, fdp::policy::Policy& local, int iterations) {
  for (int i = 0; i < iterations; ++i) {
    const auto obs = random_observation(i);
    const auto t0 = Clock::now();
    local.act(local_observation(obs), i);
    row.inproc_us.push_back(us_since(t0));
    if (auto us = timed_request(client, obs, i)) row.dist_us.push_back(*us);
  }
  row.inproc = fdp::stats::median(row.inproc_us);
  row.dist = fdp::stats::median(row.dist_us);
}

// Plain round trip: one ScoreRequest to one actor, straight from this process; every sample (us).
std::vector<double> actor_round_trip(const GraphPlace& place, const std::string& secure_dir,
                                     Vendor vendor, const std::string& checkpoint, int iterations) {
  auto participant = graph_participant(vendor, place, secure_dir, "router");  // a router's grant
  auto& p = *participant;
  auto w = p.create_writer<tp::ScoreRequest>();
  auto r = p.create_reader<tp::ScoreReply>();
  w.wait_for_matched(4, 10s);
  const auto shape = fdp::policy::component_shape(fdp::policy::Policy::load(checkpoint).config());
  tp::ScoreRequest req;
  req.router_id = "bench-ping";
  req.timestep = 10;
  req.noisy_actions.assign(16 * 4, 0.1f);
  req.action_dims = {1, 16, 4};
  req.conditioning.assign(shape.cond_dim, 0.2f);
  req.conditioning_dims = {1, static_cast<uint32_t>(shape.cond_dim)};
  req.target_components = {0};
  std::vector<double> rtt;
  for (int i = 0; i < iterations + 20; ++i) {
    req.request_id = i;
    const auto t0 = Clock::now();
    w.write(req);
    while (true) {
      auto s = r.take_wait(1s);
      if (!s) break;
      if (s->data.router_id == "bench-ping" && s->data.request_id == uint64_t(i)) {
        if (i >= 20) rtt.push_back(us_since(t0));
        break;
      }
    }
  }
  return rtt;
}

// Replies per second with `clients` threads each keeping one request in flight. They share one
// participant: several Fast DDS participants in one process can deadlock in Fast DDS 2.9.1's
// intra-process delivery (seen here), and the router batches by request, not by client.
double throughput(GraphClient& client, const std::string& mix, int clients, double seconds) {
  std::atomic<bool> go{false}, stop{false};
  std::atomic<int64_t> done{0}, failed{0};
  std::vector<std::thread> threads;
  for (int c = 0; c < clients; ++c) {
    threads.emplace_back([&, c] {
      while (!go) std::this_thread::yield();
      uint64_t n = 0;
      while (!stop) {
        auto r = client.act(random_observation(c * 100000 + n), {2, 22}, n, 0, 0, 20s);
        if (r && r->status == tp::Status::kOk && !stop) {
          ++done;
        } else if (!stop) {
          ++failed;
        }
        ++n;
      }
    });
  }
  // Warm-up second, then count.
  go = true;
  std::this_thread::sleep_for(1s);
  const int64_t start_count = done;
  const auto t0 = Clock::now();
  std::this_thread::sleep_for(std::chrono::duration<double>(seconds));
  const int64_t end_count = done;
  const double elapsed = us_since(t0) / 1e6;
  stop = true;
  for (auto& t : threads) t.join();
  if (failed) std::fprintf(stderr, "%s: %ld failed requests\n", mix.c_str(), long(failed));
  return double(end_count - start_count) / elapsed;
}

// One component's forward at batch 1 in this process, no DDS and no other process competing:
// what an actor's per-step compute costs on an idle core (median us).
double component_forward_alone(const std::string& checkpoint, int iterations) {
  torch::NoGradGuard no_grad;
  auto c = fdp::policy::load_component(checkpoint, 0);
  auto x = torch::randn({1, c.shape.horizon, c.shape.action_dim});
  auto cond = torch::randn({1, c.shape.cond_dim});
  auto cache = c.stack->prepare(cond);
  fdp::RecentSamples t;
  for (int i = 0; i < iterations + 50; ++i) {
    const auto t0 = Clock::now();
    auto eps = c.stack->forward_prepared(x, 90 - 10 * (i % 10), cond, cache.get());
    if (i >= 50) t.add(us_since(t0));
  }
  return t.percentile(0.5);
}

Row run_mix(const Mix& mix, int domain, const std::string& ckpt, const std::string& tiny,
            const std::string& pki, const Options& o) {
  Row row;
  row.mix = mix.name;
  const GraphBinaries bin{FDP_ROUTER_BIN, FDP_ACTOR_BIN};
  const std::string prefix = "bg" + std::to_string(getpid()) + "_";
  auto local = fdp::policy::Policy::load(ckpt);
  const std::string secure = mix.secure ? pki : "";
  {
    GraphPlace place{domain, prefix, mix.router, mix.actors, mix.shm};
    Graph g(bin, place, ckpt, secure);
    g.start(4, {"--step-deadline-ms", "2000"});
    GraphClient client(mix.actors, place.domain, place.prefix, "bench-client", secure, mix.shm);
    if (!client.wait_live(4, 60s)) throw std::runtime_error(mix.name + ": graph not live");
    latency(row, client, local, o.iterations);

    row.tput_batched = throughput(client, mix.name, o.clients, o.throughput_seconds);
    std::this_thread::sleep_for(400ms);
    if (auto s = client.stats("router")) {
      row.batch_p50 = (*s)["batch_size_p50"];
      row.router_rss = (*s)["peak_rss_mb"];
    }
    for (int i = 0; i < 4; ++i) {
      if (auto s = client.stats("actor" + std::to_string(i))) {
        row.actor_rss = std::max(row.actor_rss, (*s)["peak_rss_mb"]);
        row.compute = std::max(row.compute, (*s)["compute_p50_us"]);
      }
    }
    g.stop_router();
    client.forget_stats();
    g.start_router({"--step-deadline-ms", "2000", "--max-batch", "1"});
    if (!client.wait_live(4, 60s)) throw std::runtime_error(mix.name + ": router not back");
    std::this_thread::sleep_for(500ms);  // its reply writer matches our reader too
    row.tput_single = throughput(client, mix.name, o.clients, o.throughput_seconds);
    // Cyclone: two Fast DDS participants in one process can deadlock (see throughput()).
    // Secure: not measured. The publisher would need a second, learner identity in this
    // process (Cyclone takes one per domain and process) on the graph's vendor (the vendors do
    // not interoperate in secure mode), which leaves only two Fast DDS participants.
    if (!mix.secure) publish_and_apply(row, client, ckpt, place, tp::Vendor::kCycloneDds, 9);
  }
  {
    GraphPlace place{domain + 1, prefix + "tiny_", mix.router, mix.actors, mix.shm};
    Graph g(bin, place, tiny, secure);
    g.start(4, {"--step-deadline-ms", "2000"});
    {
      GraphClient client(mix.actors, place.domain, place.prefix, "bench-client", secure, mix.shm);
      if (!client.wait_live(4, 60s)) throw std::runtime_error(mix.name + ": tiny graph not live");
      for (int i = 0; i < o.iterations; ++i) client.act(random_observation(i), {2, 22}, i);
      std::this_thread::sleep_for(400ms);
      if (auto s = client.stats("router")) {
        row.step = (*s)["step_p50_us"];
        row.step90 = (*s)["step_p90_us"];
      }
      for (int i = 0; i < 4; ++i) {
        if (auto s = client.stats("actor" + std::to_string(i))) {
          row.compute_tiny = std::max(row.compute_tiny, (*s)["compute_p50_us"]);
        }
      }
    }
    // After the client is gone: the ping speaks as a router, and Cyclone takes one identity per
    // domain and process.
    row.rtt_us = actor_round_trip(place, secure, mix.actors, tiny, o.iterations * 2);
    row.rtt = row.rtt_us.empty() ? 0.0 : fdp::stats::median(row.rtt_us);
  }
  return row;
}

// A Cyclone graph of fdp_router + `actors` fdp_actor (one per component of `checkpoint`) on its
// own domain and prefix, with a client that has seen every component live.
struct CycloneGraph {
  GraphPlace place;
  Graph graph;
  std::unique_ptr<GraphClient> client;  // made once the graph has started
  CycloneGraph(const std::string& checkpoint, int domain, const std::string& tag, int deadline_ms,
               const std::string& router_bin = FDP_ROUTER_BIN, int actors = 4,
               std::vector<std::string> router_extra = {})
      : place{domain, tag + std::to_string(getpid()) + "_", Vendor::kCycloneDds,
              Vendor::kCycloneDds},
        graph({router_bin, FDP_ACTOR_BIN}, place, checkpoint) {
    router_extra.insert(router_extra.begin(), {"--step-deadline-ms", std::to_string(deadline_ms)});
    graph.start(actors, router_extra);
    client = std::make_unique<GraphClient>(Vendor::kCycloneDds, place.domain, place.prefix,
                                           "bench-client");
    if (!client->wait_live(actors, 120s)) {
      throw std::runtime_error(tag + " graph not live: " + checkpoint);
    }
  }
};

// A K-component unet1d(64,128,256) checkpoint of the bench's shape (obs 22, action 4); its path.
std::string write_unet_checkpoint(int components = 4) {
  const auto path = std::filesystem::temp_directory_path() /
                    ("fdp_bench_graph_unet" + std::to_string(components) + "_" +
                     std::to_string(getpid()) + ".pb");
  auto config = fdp::policy::default_low_dim_config(22, 4, components);
  for (auto& c : *config.mutable_components()) {
    c.clear_mlp();
    for (int d : {64, 128, 256}) c.mutable_unet1d()->add_down_dims(d);
  }
  write_checkpoint_from_config(path.string(), config);
  return path.string();
}

// A K=4 U-Net (64,128,256) graph on Cyclone: where four actors on the two cores meet one
// in-process thread computing all four components.
void unet_section(int domain, int iterations) {
  const auto path = write_unet_checkpoint();
  Row row;
  {
    auto local = fdp::policy::Policy::load(path);
    CycloneGraph g(path, domain, "bgu", 5000);
    latency(row, *g.client, local, iterations);
  }
  std::filesystem::remove(path);
  std::printf(
      "\n## U-Net graph: K=4 unet1d(64,128,256), 10 DDIM steps, Cyclone (median ms, %d requests)"
      "\n\n| in-process act(), 1 thread | distributed, 4 actors | ratio |\n|---|---|---|\n"
      "| %.1f | %.1f | %.2f× |\n",
      iterations, row.inproc / 1000, row.dist / 1000, row.dist / row.inproc);
}

// Request latency of one client while 4 simulation workers (fdp_sim eval --policy router, the
// way workers load a graph: MuJoCo stepping plus requests) evaluate through the same graph,
// against the same client on the idle graph in the same run. Each arm is a router mode (one graph
// per mode, side by side on their own domains: "join", the default, or "no-join") and a workers'
// niceness, run in alternating blocks (the first arm is the baseline); the workers' own request
// rate is read from the router's counters, so a lower latency bought with fewer episodes would
// show.
void eval_load_section(const std::string& ckpt, int domain, int iterations,
                       const std::vector<std::string>& router_modes,
                       const std::vector<int>& worker_nice, int blocks) {
  std::vector<std::unique_ptr<CycloneGraph>> graphs;
  for (size_t m = 0; m < router_modes.size(); ++m) {
    const auto& mode = router_modes[m];
    if (mode != "join" && mode != "no-join") {
      throw std::runtime_error(
          fmt::format("eval-load: router mode '{}': expected join or no-join", mode));
    }
    std::vector<std::string> extra;
    if (mode == "no-join") extra.push_back("--no-join");
    graphs.push_back(std::make_unique<CycloneGraph>(ckpt, domain + static_cast<int>(m),
                                                    "bge" + std::to_string(m), 2000, FDP_ROUTER_BIN,
                                                    4, extra));
  }
  auto measure = [&](GraphClient& client, int offset) {
    std::vector<double> us;
    for (int i = offset; i < offset + iterations; ++i) {
      if (auto t = timed_request(client, random_observation(i), i)) us.push_back(*t);
    }
    return us;
  };
  // The router's statistics published after this call (once a second).
  auto fresh_router_stats = [&](GraphClient& client) {
    client.forget_stats();
    auto s = client.wait_stats(
        "router", [](const auto&) { return true; }, 3s);
    if (!s) throw std::runtime_error("eval-load: the router published no statistics for 3 s");
    return *s;
  };
  // Untimed first: a graph's first requests pay its caches and discovery (with 20 timed requests
  // the idle figure once read slower than the loaded one).
  std::vector<double> idle;
  for (auto& g : graphs) {
    for (int i = 900000; i < 900020; ++i) timed_request(*g->client, random_observation(i), i);
    idle.push_back(fdp::stats::median(measure(*g->client, 0)));
  }
  setenv("FDP_PROGRESS", "off", 1);  // the workers' progress bars are not this report's
  struct Arm {
    size_t mode;
    int nice;
    std::vector<double> latency, worker_rate, batch, joined;
  };
  std::vector<Arm> arms;
  for (size_t m = 0; m < router_modes.size(); ++m) {
    for (int n : worker_nice) arms.push_back({m, n});
  }
  int offset = 100000;
  for (int b = 0; b < blocks; ++b) {
    for (auto& arm : arms) {
      auto& g = *graphs[arm.mode];
      std::vector<std::unique_ptr<ChildProcess>> workers;
      for (int w = 0; w < 4; ++w) {
        workers.push_back(std::make_unique<ChildProcess>(std::vector<std::string>{
            FDP_SIM_BIN, "eval", "--task", "reach", "--episodes", "1000", "--policy", "router",
            "--threads", "1", "--seed", std::to_string(2000000 + 1000 * w), "--dds", "cyclonedds",
            "--domain", std::to_string(g.place.domain), "--topic-prefix", g.place.prefix}));
        // Set before the worker has loaded anything.
        const pid_t pid = workers.back()->pid();
        if (setpriority(PRIO_PROCESS, pid, arm.nice) != 0) {
          throw std::runtime_error(
              fmt::format("eval-load: setpriority of worker {} (pid {}) to {}: {}", w, pid,
                          arm.nice, std::strerror(errno)));
        }
      }
      std::this_thread::sleep_for(3s);  // the workers find the router and start stepping
      const auto before = fresh_router_stats(*g.client);
      arm.latency.push_back(fdp::stats::median(measure(*g.client, offset)));
      offset += iterations;
      const auto after = fresh_router_stats(*g.client);
      const double seconds = after.at("time_s") - before.at("time_s");
      const double requests = after.at("requests") - before.at("requests");
      const double worker_requests = requests - iterations;
      arm.worker_rate.push_back(seconds > 0 ? worker_requests / seconds : 0);
      arm.batch.push_back(after.at("batch_size_p50"));
      arm.joined.push_back(
          requests > 0 ? (after.at("joined_in_flight") - before.at("joined_in_flight")) / requests
                       : 0);
      for (auto& w : workers) w->kill(SIGINT);
      for (auto& w : workers) w->wait(10s);
    }
  }
  const double base = fdp::stats::median(arms[0].latency);
  const double base_rate = fdp::stats::median(arms[0].worker_rate);
  std::printf(
      "\n## Latency under evaluation load: K=4 mlp(w128,d3), Cyclone, one client, while 4 "
      "fdp_sim eval workers step episodes through the same graph (%d requests per block, %d "
      "blocks per arm, alternating; medians of the blocks' medians; the first arm is the "
      "baseline)\n\n",
      iterations, blocks);
  for (size_t m = 0; m < router_modes.size(); ++m) {
    std::printf("idle graph, router %s: %.0f µs\n\n", router_modes[m].c_str(), idle[m]);
  }
  std::printf(
      "| router | workers' niceness | under evaluation load (µs) | / idle | / first arm | "
      "workers' requests/s | / first arm | requests per step p50 | joined in flight |\n"
      "|---|---|---|---|---|---|---|---|---|\n");
  for (const auto& arm : arms) {
    const double l = fdp::stats::median(arm.latency);
    const double r = fdp::stats::median(arm.worker_rate);
    std::printf("| %s | %d | %.0f | %.2f× | %.2f× | %.0f | %.2f× | %.0f | %.0f%% |\n",
                router_modes[arm.mode].c_str(), arm.nice, l, l / idle[arm.mode], l / base, r,
                base_rate > 0 ? r / base_rate : 0, fdp::stats::median(arm.batch),
                100 * fdp::stats::median(arm.joined));
  }
}

// Latency when requests arrive unsynchronised (robots on their own control clocks, not
// evaluation workers that all wait on the same batch): `clients` threads, each sleeping an
// exponential think time (mean `think_ms`) before every request, for `seconds` per block, on one
// graph per router mode (as eval_load_section), modes alternating. Medians over each block's
// requests, then of the blocks' medians.
void arrivals_section(const std::string& ckpt, int domain, const std::vector<std::string>& modes,
                      int clients, double think_ms, double seconds, int blocks) {
  std::vector<std::unique_ptr<CycloneGraph>> graphs;
  for (size_t m = 0; m < modes.size(); ++m) {
    std::vector<std::string> extra;
    if (modes[m] == "no-join") extra.push_back("--no-join");
    graphs.push_back(std::make_unique<CycloneGraph>(ckpt, domain + static_cast<int>(m),
                                                    "bga" + std::to_string(m), 2000, FDP_ROUTER_BIN,
                                                    4, extra));
    for (int i = 900000; i < 900020; ++i)
      timed_request(*graphs[m]->client, random_observation(i), i);
  }
  struct Arm {
    std::vector<double> p50, p90, rate, per_step;
  };
  std::vector<Arm> arms(modes.size());
  std::atomic<int> next_seed{0};
  for (int b = 0; b < blocks; ++b) {
    for (size_t m = 0; m < modes.size(); ++m) {
      auto& client = *graphs[m]->client;
      std::mutex mu;
      std::vector<double> us;
      const auto until = Clock::now() + std::chrono::duration<double>(seconds);
      std::vector<std::thread> threads;
      for (int c = 0; c < clients; ++c) {
        threads.emplace_back([&, c] {
          std::mt19937 rng(1000 * b + 10 * static_cast<int>(m) + c);
          std::exponential_distribution<double> think(1.0 / think_ms);
          while (Clock::now() < until) {
            std::this_thread::sleep_for(std::chrono::duration<double, std::milli>(think(rng)));
            const int i = next_seed++;
            if (auto t = timed_request(client, random_observation(i), i)) {
              std::lock_guard<std::mutex> lock(mu);
              us.push_back(*t);
            }
          }
        });
      }
      for (auto& t : threads) t.join();
      client.forget_stats();
      auto st = client.wait_stats(
          "router", [](const auto&) { return true; }, 3s);
      arms[m].p50.push_back(fdp::stats::median(us));
      arms[m].p90.push_back(fdp::stats::percentile(us, 0.9));
      arms[m].rate.push_back(static_cast<double>(us.size()) / seconds);
      arms[m].per_step.push_back(st ? st->at("batch_size_p50") : 0);
    }
  }
  std::printf(
      "\n## Latency of unsynchronised requests: K=4 mlp(w128,d3), Cyclone, %d clients each "
      "waiting an exponential think time (mean %.1f ms) before every request, %.0f s per block, "
      "%d blocks per router mode, alternating; medians of the blocks' figures\n\n"
      "| router | latency p50 (µs) | / first | latency p90 (µs) | / first | requests/s | "
      "requests per step p50 |\n|---|---|---|---|---|---|---|\n",
      clients, think_ms, seconds, blocks);
  const double base50 = fdp::stats::median(arms[0].p50), base90 = fdp::stats::median(arms[0].p90);
  for (size_t m = 0; m < modes.size(); ++m) {
    const double p50 = fdp::stats::median(arms[m].p50), p90 = fdp::stats::median(arms[m].p90);
    std::printf("| %s | %.0f | %.2f× | %.0f | %.2f× | %.0f | %.0f |\n", modes[m].c_str(), p50,
                p50 / base50, p90, p90 / base90, fdp::stats::median(arms[m].rate),
                fdp::stats::median(arms[m].per_step));
  }
}

// Top-2 of K=4 against all four on the same requests, interleaved: in process (act() with
// top_k) and through a Cyclone graph of 4 actors, where the router asks only the actors of the
// chosen components. Medians, us.
struct TopkCell {
  double inproc_all = 0, inproc_top2 = 0, dist_all = 0, dist_top2 = 0;
  int failed = 0;
};

TopkCell topk_latency(const std::string& ckpt, int domain, const std::string& tag, int iterations,
                      int deadline_ms) {
  auto local = fdp::policy::Policy::load(ckpt);
  CycloneGraph g(ckpt, domain, tag, deadline_ms);
  std::vector<double> ia, i2, da, d2;
  fdp::policy::ActOptions top2;
  top2.top_k = 2;
  TopkCell cell;
  for (int i = 0; i < iterations; ++i) {
    const auto obs = random_observation(i);
    const auto ob = local_observation(obs);
    auto t0 = Clock::now();
    local.act(ob, i);
    ia.push_back(us_since(t0));
    t0 = Clock::now();
    local.act(ob, i, top2);
    i2.push_back(us_since(t0));
    for (uint32_t k : {0u, 2u}) {
      if (auto us = timed_request(*g.client, obs, i, k)) {
        (k == 0 ? da : d2).push_back(*us);
      } else {
        ++cell.failed;
      }
    }
  }
  cell.inproc_all = fdp::stats::median(ia);
  cell.inproc_top2 = fdp::stats::median(i2);
  cell.dist_all = fdp::stats::median(da);
  cell.dist_top2 = fdp::stats::median(d2);
  return cell;
}

// The messaging cell alone (width-8 components, Cyclone, one client sending back to back) for
// `seconds`, under `perf record -a` writing `out`: where a denoising step's time goes, per
// process and library. Prints the requests answered and the router's step median.
void profile_messaging(const std::string& tiny, int domain, const std::string& out,
                       double seconds) {
  CycloneGraph g(tiny, domain, "bgp", 2000);
  auto& client = *g.client;
  for (int i = 0; i < 50; ++i) client.act(random_observation(i), {2, 22}, i);  // warm
  ChildProcess perf({"/usr/bin/perf", "record", "-a", "-F", "1999", "-o", out});
  std::this_thread::sleep_for(1s);  // perf is recording
  int answered = 0;
  const auto end = Clock::now() + std::chrono::duration<double>(seconds);
  for (int i = 0; Clock::now() < end; ++i) {
    auto r = client.act(random_observation(i), {2, 22}, i);
    if (r && r->status == tp::Status::kOk) ++answered;
  }
  perf.kill(SIGINT);
  perf.wait(30s);
  std::this_thread::sleep_for(400ms);
  double step = 0;
  if (auto st = client.stats("router")) step = (*st)["step_p50_us"];
  std::printf(
      "profiled %.0f s: %d requests answered (10 denoising steps each), router step p50 "
      "%.0f us; perf data in %s\n",
      seconds, answered, step, out.c_str());
}

// What /proc says of a process: its main thread's voluntary context switches (the router's
// denoising loop runs there) and the CPU time of all its threads, in seconds.
struct ProcCounters {
  double switches = 0, cpu_s = 0;
};
ProcCounters proc_counters(pid_t pid) {
  ProcCounters c;
  std::ifstream status("/proc/" + std::to_string(pid) + "/status");
  for (std::string line; std::getline(status, line);) {
    if (line.rfind("voluntary_ctxt_switches:", 0) == 0) c.switches = std::stod(line.substr(24));
  }
  std::ifstream stat("/proc/" + std::to_string(pid) + "/stat");
  std::string all((std::istreambuf_iterator<char>(stat)), std::istreambuf_iterator<char>());
  std::istringstream fields(all.substr(all.rfind(')') + 2));  // after "pid (comm) "
  std::vector<std::string> f{std::istream_iterator<std::string>(fields), {}};
  if (f.size() > 12) c.cpu_s = (std::stod(f[11]) + std::stod(f[12])) / sysconf(_SC_CLK_TCK);
  return c;
}

// The messaging cell with this build's router (A) and another router binary (B), alternating
// `pairs` times, `seconds` each: per denoising step, the router's main-thread wake-ups
// (voluntary context switches) and its CPU time, medians and the ratio B / A. For a change to
// the router's step path, measured against the router before it in the same run.
void router_ab(const std::string& tiny, int domain, const std::string& other, int pairs,
               double seconds) {
  struct Run {
    double steps = 0, switches = 0, cpu_us = 0;
  };
  auto run = [&](const std::string& bin, const std::string& tag) {
    CycloneGraph g(tiny, domain, tag, 2000, bin);
    auto& client = *g.client;
    for (int i = 0; i < 50; ++i) client.act(random_observation(i), {2, 22}, i);  // warm
    const pid_t pid = g.graph.router()->pid();
    const auto before = proc_counters(pid);
    int answered = 0;
    const auto end = Clock::now() + std::chrono::duration<double>(seconds);
    for (int i = 0; Clock::now() < end; ++i) {
      auto r = client.act(random_observation(i), {2, 22}, i);
      if (r && r->status == tp::Status::kOk && !r->degraded) ++answered;
    }
    const auto after = proc_counters(pid);
    Run out;
    out.steps = answered * 10.0;
    out.switches = (after.switches - before.switches) / out.steps;
    out.cpu_us = (after.cpu_s - before.cpu_s) * 1e6 / out.steps;
    return out;
  };
  std::printf(
      "\n## Router A/B: this build's fdp_router (A) against %s (B), messaging cell, Cyclone, "
      "%d pairs of %.0f s\n\n| run | A: steps | A: router wake-ups per step | A: router CPU per "
      "step (µs) | B: steps | B: wake-ups per step | B: CPU per step (µs) |\n"
      "|---|---|---|---|---|---|---|\n",
      other.c_str(), pairs, seconds);
  std::vector<double> aw, ac, bw, bc;
  for (int i = 0; i < pairs; ++i) {
    const auto a = run(FDP_ROUTER_BIN, "bga");
    const auto b = run(other, "bgb");
    aw.push_back(a.switches);
    ac.push_back(a.cpu_us);
    bw.push_back(b.switches);
    bc.push_back(b.cpu_us);
    std::printf("| %d | %.0f | %.2f | %.0f | %.0f | %.2f | %.0f |\n", i + 1, a.steps, a.switches,
                a.cpu_us, b.steps, b.switches, b.cpu_us);
    std::fflush(stdout);
  }
  const double maw = fdp::stats::median(aw), mac = fdp::stats::median(ac),
               mbw = fdp::stats::median(bw), mbc = fdp::stats::median(bc);
  std::printf(
      "| **median** | | **%.2f** | **%.0f** | | **%.2f** | **%.0f** |\n\nB / A: wake-ups per "
      "step %.2f×, router CPU per step %.2f×\n",
      maw, mac, mbw, mbc, mbw / maw, mbc / mac);
}

// Pins every thread of process `pid` (0: this one) to `cpus` (empty: every CPU). Threads made
// later inherit it from the thread that makes them.
void pin(pid_t pid, const std::vector<int>& cpus) {
  cpu_set_t set;
  CPU_ZERO(&set);
  const long n = sysconf(_SC_NPROCESSORS_ONLN);
  for (long c = 0; c < n; ++c) {
    if (cpus.empty() || std::find(cpus.begin(), cpus.end(), c) != cpus.end()) CPU_SET(c, &set);
  }
  const std::string dir =
      "/proc/" + (pid == 0 ? std::string("self") : std::to_string(pid)) + "/task";
  DIR* d = opendir(dir.c_str());
  if (!d) throw std::runtime_error("cannot list " + dir);
  while (dirent* e = readdir(d)) {
    if (e->d_name[0] == '.') continue;
    if (sched_setaffinity(std::atoi(e->d_name), sizeof set, &set) != 0) {
      std::fprintf(stderr, "sched_setaffinity(%s) failed\n", e->d_name);
    }
  }
  closedir(d);
}

// One core per process where two cores allow it, against the scheduler's choice, on the same
// graph in alternating blocks: (1) router -> 1 actor (width-8): router and this client on CPU 0,
// the actor on CPU 1: one core per process for the step; (2) router -> 4 actors: the router and
// client on CPU 0, the four actors sharing CPU 1; (3) a K=2 U-Net graph, each actor on a core
// of its own, against act() on one thread in this process: the U-Net ratio with a core per
// actor. Per block: the router's step median (its statistics, a window of 4096 steps, fresh
// each block of >= 410 requests) and the request median.
void pinned_section(int domain, int iterations, int pairs) {
  const auto dir = std::filesystem::temp_directory_path();
  const std::string tiny1 = dir / ("fdp_bench_graph_tiny1_" + std::to_string(getpid()) + ".pb");
  const std::string tiny4 = dir / ("fdp_bench_graph_tiny4_" + std::to_string(getpid()) + ".pb");
  write_test_checkpoint(tiny1, 1, 1, 8);
  write_test_checkpoint(tiny4, 4, 1, 8);
  const int n = std::max(iterations, 450);  // > 4096 steps: the step statistics are this block's
  struct Cell {
    std::vector<double> step_free, step_pinned, req_free, req_pinned;
  };
  auto messaging = [&](const std::string& ckpt, int actors, const std::string& tag, int dom) {
    CycloneGraph cg(ckpt, dom, tag, 2000, FDP_ROUTER_BIN, actors);
    auto& g = cg.graph;
    auto& client = *cg.client;
    for (int i = 0; i < 50; ++i) client.act(random_observation(i), {2, 22}, i);  // warm
    Cell cell;
    for (int p = 0; p < 2 * pairs; ++p) {
      const bool pinned = p % 2 == 1;
      pin(0, pinned ? std::vector<int>{0} : std::vector<int>{});
      pin(g.router()->pid(), pinned ? std::vector<int>{0} : std::vector<int>{});
      for (int a = 0; a < actors; ++a) {
        pin(g.actor(a)->pid(), pinned ? std::vector<int>{1} : std::vector<int>{});
      }
      std::vector<double> us;
      for (int i = 0; i < n; ++i) {
        if (auto t = timed_request(client, random_observation(p * n + i), p * n + i)) {
          us.push_back(*t);
        }
      }
      std::this_thread::sleep_for(300ms);
      double step = 0;
      if (auto st = client.stats("router")) step = (*st)["step_p50_us"];
      (pinned ? cell.step_pinned : cell.step_free).push_back(step);
      (pinned ? cell.req_pinned : cell.req_free).push_back(fdp::stats::median(us));
    }
    pin(0, {});
    return cell;
  };
  const auto k1 = messaging(tiny1, 1, "bgq", domain);
  const auto k4 = messaging(tiny4, 4, "bgr", domain + 1);
  std::filesystem::remove(tiny1);
  std::filesystem::remove(tiny4);

  // U-Net K=2: in process on one thread against the graph, free or one core per actor.
  const auto unet = write_unet_checkpoint(2);
  std::vector<double> in_free, in_pinned, dist_free, dist_pinned;
  {
    auto local = fdp::policy::Policy::load(unet);
    CycloneGraph g(unet, domain + 2, "bgw", 5000, FDP_ROUTER_BIN, 2);
    const int m = std::max(10, iterations / 20);
    for (int i = 0; i < 3; ++i) timed_request(*g.client, random_observation(i), i);  // warm
    for (int p = 0; p < 2 * pairs; ++p) {
      const bool pinned = p % 2 == 1;
      for (int a = 0; a < 2; ++a) {
        pin(g.graph.actor(a)->pid(), pinned ? std::vector<int>{a} : std::vector<int>{});
      }
      std::vector<double> in, dist;
      for (int i = 0; i < m; ++i) {
        const auto obs = random_observation(1000 + p * m + i);
        const auto t0 = Clock::now();
        local.act(local_observation(obs), i);
        in.push_back(us_since(t0));
        if (auto t = timed_request(*g.client, obs, i)) dist.push_back(*t);
      }
      (pinned ? in_pinned : in_free).push_back(fdp::stats::median(in));
      (pinned ? dist_pinned : dist_free).push_back(fdp::stats::median(dist));
    }
  }
  std::filesystem::remove(unet);
  using fdp::stats::median;
  std::printf(
      "\n## One core per process by pinning (2 cores), Cyclone, %d blocks of each arrangement "
      "alternating on the same graph (median of the blocks' medians)\n\n"
      "| graph | scheduler's choice | pinned | pinned / free | how pinned "
      "|\n|---|---|---|---|---|\n",
      pairs);
  const auto messaging_rows = [](const char* graph, const Cell& c, const char* how) {
    std::printf("| %s, width 8: router's step (µs) | %.0f | %.0f | %.2f× | %s |\n", graph,
                median(c.step_free), median(c.step_pinned),
                median(c.step_pinned) / median(c.step_free), how);
    std::printf("| … request, 10 steps (µs) | %.0f | %.0f | %.2f× | |\n", median(c.req_free),
                median(c.req_pinned), median(c.req_pinned) / median(c.req_free));
  };
  messaging_rows("router → 1 actor", k1, "router + client CPU 0, actor CPU 1");
  messaging_rows("router → 4 actors", k4, "router + client CPU 0, 4 actors CPU 1");
  std::printf(
      "| K=2 unet1d(64,128,256), 10 DDIM steps: in-process act(), 1 thread (ms) | %.1f | %.1f | "
      "| (this process not pinned) |\n",
      median(in_free) / 1000, median(in_pinned) / 1000);
  std::printf(
      "| … distributed, 2 actors (ms) | %.1f | %.1f | %.2f× | actor i on CPU i, router free |\n",
      median(dist_free) / 1000, median(dist_pinned) / 1000,
      median(dist_pinned) / median(dist_free));
  std::printf("| … distributed / in-process | %.2f× | %.2f× | | |\n",
              median(dist_free) / median(in_free), median(dist_pinned) / median(in_pinned));
}

void topk_section(const std::string& mlp_ckpt, int domain, int iterations) {
  const auto unet = write_unet_checkpoint();
  const auto mlp = topk_latency(mlp_ckpt, domain, "bgk", iterations, 2000);
  const int unet_iterations = std::max(20, iterations / 10);
  const auto u = topk_latency(unet, domain + 1, "bgv", unet_iterations, 5000);
  std::filesystem::remove(unet);
  std::printf(
      "\n## Top-2 of K=4 against all four, the same requests interleaved, Cyclone (median µs)"
      "\n\n| components | requests | in process: all | top-2 | ratio | distributed (4 actors): "
      "all | top-2 | ratio (target ≤ 0.55) | failed |\n|---|---|---|---|---|---|---|---|---|\n");
  const auto row = [](const char* name, int n, const TopkCell& c) {
    std::printf("| %s | %d | %.0f | %.0f | %.2f× | %.0f | %.0f | %.2f× | %d |\n", name, n,
                c.inproc_all, c.inproc_top2, c.inproc_top2 / c.inproc_all, c.dist_all, c.dist_top2,
                c.dist_top2 / c.dist_all, c.failed);
  };
  row("mlp(w128,d3)", iterations, mlp);
  row("unet1d(64,128,256)", unet_iterations, u);
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"fdp_bench_graph: distributed graph vs in-process policy"};
  Options o;
  app.add_option("--iterations", o.iterations, "requests per latency measurement");
  app.add_option("--seconds", o.throughput_seconds, "throughput measurement length");
  app.add_option("--clients", o.clients, "concurrent clients for throughput");
  app.add_option("--only", o.only,
                 "run only these mixes, comma-separated: cyclone, fast, mixed-fc, mixed-cf, "
                 "cyclone-secure, fast-secure, fast-shm");
  app.add_flag("--unet", o.unet, "also the U-Net graph section (K=4 unet1d(64,128,256))");
  app.add_flag("--eval-load", o.eval_load,
               "also the latency of one client while 4 fdp_sim eval workers use the graph");
  app.add_option("--worker-nice", o.worker_nice,
                 "eval-load: the workers' niceness in each arm, the first the baseline")
      ->delimiter(',')
      ->check(CLI::Range(0, 19));
  app.add_option("--eval-routers", o.eval_routers,
                 "eval-load: router modes (join, no-join), one graph each, the first the baseline")
      ->delimiter(',');
  app.add_flag("--arrivals", o.arrivals,
               "also the latency of unsynchronised clients (exponential think times) per router "
               "mode of --eval-routers");
  app.add_option("--arrival-clients", o.arrival_clients, "arrivals: client threads")
      ->check(CLI::Range(1, 64));
  app.add_option("--arrival-think-ms", o.arrival_think_ms, "arrivals: mean think time")
      ->check(CLI::PositiveNumber);
  app.add_option("--arrival-seconds", o.arrival_seconds, "arrivals: seconds per block")
      ->check(CLI::PositiveNumber);
  app.add_option("--eval-blocks", o.eval_blocks, "eval-load and arrivals: blocks per arm")
      ->check(CLI::Range(1, 100));
  app.add_option("--profile", o.profile,
                 "only profile the messaging cell with perf record -a into this file");
  app.add_option("--profile-seconds", o.profile_seconds, "length of the profiled run");
  app.add_option("--ab-router", o.ab_router,
                 "only compare this build's fdp_router with the router binary given, alternating "
                 "on the messaging cell (--ab-pairs runs each, --profile-seconds long)");
  app.add_option("--ab-pairs", o.ab_pairs, "runs of each router in --ab-router");
  app.add_flag("--topk", o.topk,
               "also top-2 of K=4 against all four, in process and distributed (mlp and U-Net)");
  app.add_flag("--pinned", o.pinned,
               "also one core per process by pinning (router -> 1 and 4 actors; a K=2 U-Net)");
  app.add_option("--plot", o.plot,
                 "also write the latency distributions: PREFIX_latency.png (requests) and "
                 "PREFIX_round_trip.png (one actor)");
  CLI11_PARSE(app, argc, argv);
  fdp::runtime::prepare_process(argv, {1});
  torch::set_num_threads(1);

  const auto dir = std::filesystem::temp_directory_path();
  const std::string ckpt = (dir / ("fdp_bench_graph_k4_" + std::to_string(getpid()) + ".pb"));
  const std::string tiny = (dir / ("fdp_bench_graph_tiny_" + std::to_string(getpid()) + ".pb"));
  write_test_checkpoint(ckpt, 4, 1, 128);
  write_test_checkpoint(tiny, 4, 1, 8);
  if (!o.ab_router.empty() || !o.profile.empty()) {
    if (!o.ab_router.empty()) {
      char date[32];
      const auto now = std::time(nullptr);
      std::strftime(date, sizeof date, "%Y-%m-%d %H:%M UTC", std::gmtime(&now));
      std::printf("Run %s, load average %s\n", date, load_average().c_str());
      router_ab(tiny, 152, o.ab_router, o.ab_pairs, o.profile_seconds);
    } else {
      profile_messaging(tiny, 151, o.profile, o.profile_seconds);
    }
    std::filesystem::remove(ckpt);
    std::filesystem::remove(tiny);
    return 0;
  }

  const std::vector<Mix> mixes = {
      {"cyclone", "Cyclone", Vendor::kCycloneDds, Vendor::kCycloneDds},
      {"fast", "Fast DDS", Vendor::kFastDds, Vendor::kFastDds},
      {"mixed-fc", "mixed (router Fast, actors Cyclone)", Vendor::kFastDds, Vendor::kCycloneDds},
      {"mixed-cf", "mixed (router Cyclone, actors Fast)", Vendor::kCycloneDds, Vendor::kFastDds},
      {"cyclone-secure", "Cyclone, secure", Vendor::kCycloneDds, Vendor::kCycloneDds, true},
      {"fast-secure", "Fast DDS, secure", Vendor::kFastDds, Vendor::kFastDds, true},
      {"fast-shm", "Fast DDS, shared memory", Vendor::kFastDds, Vendor::kFastDds, false, true},
  };
  // One PKI for the secure mixes, made by the script users run.
  const std::string pki = (dir / ("fdp_bench_graph_pki_" + std::to_string(getpid()))).string();
  if (!make_pki(pki)) std::fprintf(stderr, "make_pki.sh failed; secure mixes will fail\n");
  std::printf("load average at start: %s; %d iterations per latency cell, %d clients, %.0f s\n\n",
              load_average().c_str(), o.iterations, o.clients, o.throughput_seconds);
  std::printf(
      "One component's forward at batch 1 alone in this process (median µs): width 128 "
      "%.0f, width 8 %.0f\n\n",
      component_forward_alone(ckpt, 1000), component_forward_alone(tiny, 1000));
  std::vector<Row> rows;
  int domain = 135;
  for (const auto& m : mixes) {
    if (!o.only.empty() && ("," + o.only + ",").find("," + m.key + ",") == std::string::npos) {
      continue;
    }
    std::fprintf(stderr, "running %s\n", m.name.c_str());
    std::fflush(stdout);
    rows.push_back(run_mix(m, domain, ckpt, tiny, pki, o));
    domain += 2;
  }
  std::printf("## Latency at batch 1, K=4 mlp(w128,d3), 10 DDIM steps (median µs)\n\n");
  std::printf(
      "| vendors | in-process act() | distributed | ratio (target ≤ 1.3) | actor compute per step "
      "(slowest actor's median, wall clock) |\n|---|---|---|---|---|\n");
  for (const auto& r : rows) {
    std::printf("| %s | %.0f | %.0f | %.2f× | %.0f |\n", r.mix.c_str(), r.inproc, r.dist,
                r.dist / r.inproc, r.compute);
  }
  std::printf(
      "\n## Messaging per denoising step, router → 4 actors → router, width-8 components (µs)\n\n");
  std::printf(
      "| vendors | step median (target ≤ 150) | step p90 | plain round trip to one actor (median) "
      "| "
      "actor compute per step |\n|---|---|---|---|---|\n");
  for (const auto& r : rows) {
    std::printf("| %s | %.0f | %.0f | %.0f | %.0f |\n", r.mix.c_str(), r.step, r.step90, r.rtt,
                r.compute_tiny);
  }
  std::printf("\n## Throughput, %d concurrent clients (replies/s)\n\n", o.clients);
  std::printf(
      "| vendors | batched | one at a time | ratio (target ≥ 4) | batch size median "
      "|\n|---|---|---|---|---|\n");
  for (const auto& r : rows) {
    std::printf("| %s | %.0f | %.0f | %.2f× | %.0f |\n", r.mix.c_str(), r.tput_batched,
                r.tput_single, r.tput_batched / r.tput_single, r.batch_p50);
  }
  std::printf("\n## Peak resident memory while serving (MB)\n\n");
  std::printf(
      "| vendors | router (target ≤ 300) | largest actor (target ≤ 250) |\n|---|---|---|\n");
  for (const auto& r : rows) {
    std::printf("| %s | %.0f | %.0f |\n", r.mix.c_str(), r.router_rss, r.actor_rss);
  }
  std::printf(
      "\n## One full parameter version streamed into the serving graph (median of 9, ms)\n\n"
      "4 components + encoder + router, %s; \"applied\" = until all 4 actors announce it, while "
      "a client streams requests (actors switch between requests).\n\n",
      "chunked at 60 KiB");
  std::printf(
      "| vendors | publish (write every chunk) | published → applied by all actors |\n"
      "|---|---|---|\n");
  for (const auto& r : rows) {
    if (r.publish_ms == 0) {
      std::printf("| %s | not measured (secure) | not measured (secure) |\n", r.mix.c_str());
    } else {
      std::printf("| %s | %.1f | %.1f |\n", r.mix.c_str(), r.publish_ms, r.apply_ms);
    }
  }
  if (!o.plot.empty()) {
    namespace plot = fdp::learner::plot;
    std::vector<std::pair<std::string, std::vector<double>>> requests, trips;
    std::vector<double> inproc;
    for (const auto& r : rows) inproc.insert(inproc.end(), r.inproc_us.begin(), r.inproc_us.end());
    requests.emplace_back("in-process act() (all runs)", inproc);
    for (const auto& r : rows) {
      requests.emplace_back(r.mix, r.dist_us);
      trips.emplace_back(r.mix, r.rtt_us);
    }
    plot::write_line_chart(o.plot + "_latency.png",
                           plot::quantile_chart("request latency, K=4 mlp(w128,d3), 10 DDIM steps",
                                                "latency (us, log scale)", requests));
    plot::write_line_chart(o.plot + "_round_trip.png",
                           plot::quantile_chart("round trip to one actor, width-8 component",
                                                "latency (us, log scale)", trips));
    std::printf("\nplots: %s_latency.png, %s_round_trip.png\n", o.plot.c_str(), o.plot.c_str());
  }
  if (o.unet) unet_section(147, std::max(20, o.iterations / 10));
  if (o.eval_load) {
    eval_load_section(ckpt, 148, o.iterations, o.eval_routers, o.worker_nice, o.eval_blocks);
  }
  if (o.arrivals) {
    arrivals_section(ckpt, 154, o.eval_routers, o.arrival_clients, o.arrival_think_ms,
                     o.arrival_seconds, o.eval_blocks);
  }
  if (o.topk) topk_section(ckpt, 150, o.iterations);
  if (o.pinned) pinned_section(153, o.iterations, 3);
  std::printf("\nload average at end: %s\n", load_average().c_str());
  std::filesystem::remove(ckpt);
  std::filesystem::remove(tiny);
  std::filesystem::remove_all(pki);
  return 0;
}
