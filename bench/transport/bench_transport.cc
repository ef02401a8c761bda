// fdp_bench_transport: DDS round-trip latency per vendor pair, and the router's per-step fan-out
// (one ScoreRequest -> 4 echo actors -> 4 ScoreReplies), between real processes over loopback.
// The peers are fdp_transport_probe children (echo mode). Prints markdown tables.
//
//   fdp_bench_transport [--iterations N] [--warmup N] [--domain D] [--peers N]
//                       [--sections rt,fanout,events] [--only "Cyclone -> Cyclone"]
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <condition_variable>
#include <cstdio>
#include <fstream>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "common/error.h"
#include "common/log.h"
#include "common/runtime_env.h"
#include "common/stats.h"
#include "tests/transport/child_process.h"
#include "transport/participant.h"

#ifndef FDP_TRANSPORT_PROBE
#error "FDP_TRANSPORT_PROBE must name the probe executable"
#endif

namespace tp = fdp::transport;
using namespace std::chrono_literals;
using Clock = std::chrono::steady_clock;

namespace {

struct Options {
  int iterations = 3000;
  int warmup = 300;
  int domain = 120;
  std::string sections = "rt,fanout,events";  // which tables to print
  int peers = 4;                              // fan-out width
  std::string only;                           // run only the setup whose name contains this
};

struct Setup {
  tp::Vendor local;
  tp::Vendor peer;
  bool shm = false;  // Fast DDS shared memory on both sides (Fast<->Fast only)
  std::string name() const {
    auto v = [](tp::Vendor x) { return x == tp::Vendor::kFastDds ? "Fast" : "Cyclone"; };
    return std::string(v(local)) + " -> " + v(peer) + (shm ? " (SHM)" : "");
  }
};

struct Stats {
  double median_us = 0, p90_us = 0, p99_us = 0;
  int lost = 0;
};

Stats summarize(std::vector<double> us, int lost) {
  Stats s;
  s.lost = lost;
  if (us.empty()) return s;
  s.median_us = fdp::stats::percentile(us, 0.5);
  s.p90_us = fdp::stats::percentile(us, 0.9);
  s.p99_us = fdp::stats::percentile(us, 0.99);
  return s;
}

std::unique_ptr<fdp::testing::ChildProcess> start_echo(const Setup& s, int domain,
                                                       const std::string& prefix, int echo_id) {
  std::vector<std::string> argv = {FDP_TRANSPORT_PROBE,
                                   "--dds",
                                   tp::to_string(s.peer),
                                   "--domain",
                                   std::to_string(domain),
                                   "--prefix",
                                   prefix,
                                   "--mode",
                                   "echo",
                                   "--echo-id",
                                   std::to_string(echo_id)};
  if (s.shm) argv.push_back("--fastdds-shm");
  auto c = std::make_unique<fdp::testing::ChildProcess>(argv);
  if (!c->expect_line("READY", 10s)) fdp::fail("echo peer {} did not start", s.name());
  return c;
}

// One request, `peers` replies with its request id; returns round-trip times in µs.
Stats measure(tp::Writer<tp::ScoreRequest>& w, tp::Reader<tp::ScoreReply>& r, int peers,
              size_t payload_bytes, const Options& o, uint64_t& next_id) {
  tp::ScoreRequest req;
  req.router_id = "bench";
  req.noisy_actions.assign(std::max<size_t>(1, payload_bytes / 4), 0.5f);
  req.action_dims = {static_cast<uint32_t>(req.noisy_actions.size())};
  std::vector<double> us;
  us.reserve(o.iterations);
  int lost = 0;
  for (int i = 0; i < o.warmup + o.iterations; ++i) {
    req.request_id = ++next_id;
    req.step_index = static_cast<uint32_t>(i % 10);
    const auto t0 = Clock::now();
    w.write(req);
    int got = 0;
    const auto deadline = t0 + 1s;
    while (got < peers && Clock::now() < deadline) {
      auto s = r.take_wait(deadline - Clock::now());
      if (s && s->info.valid_data && s->data.request_id == req.request_id) ++got;
    }
    const double dt = std::chrono::duration<double, std::micro>(Clock::now() - t0).count();
    if (got < peers) {
      ++lost;
      continue;
    }
    if (i >= o.warmup) us.push_back(dt);
  }
  return summarize(std::move(us), lost);
}

struct Connected {
  Connected() = default;
  Connected(Connected&&) = default;
  // Peers exit cleanly (a SIGKILL would leave Fast DDS shared-memory segments behind).
  ~Connected() {
    for (auto& p : peers) {
      if (!p) continue;
      try {
        p->write_line("exit");
        p->wait(3s);
      } catch (const std::exception&) {
        // already gone; the ChildProcess destructor reaps it
      }
    }
  }
  std::vector<std::unique_ptr<fdp::testing::ChildProcess>> peers;
  std::shared_ptr<tp::Participant> participant;
  tp::Writer<tp::ScoreRequest> writer;
  tp::Reader<tp::ScoreReply> reader;
};

Connected connect(const Setup& s, int domain, int n_peers,
                  tp::ReaderCallbacks<tp::ScoreReply> callbacks = {}) {
  Connected c;
  const std::string prefix = fmt::format("b{}_", getpid());
  for (int i = 0; i < n_peers; ++i) c.peers.push_back(start_echo(s, domain, prefix, i));
  tp::ParticipantOptions po;
  po.name = "bench";
  po.topic_prefix = prefix;
  po.fastdds_shared_memory = s.shm;
  c.participant = tp::make_participant(s.local, domain, po);
  c.writer = c.participant->create_writer<tp::ScoreRequest>();
  c.reader = c.participant->create_reader<tp::ScoreReply>(std::move(callbacks));
  if (!c.writer.wait_for_matched(n_peers, 10s) || !c.reader.wait_for_matched(n_peers, 10s)) {
    fdp::fail("{}: peers did not match", s.name());
  }
  std::this_thread::sleep_for(300ms);  // let the peers' side of discovery settle too
  return c;
}

// Event-driven variant: the reply callback (middleware thread) sends the next request as soon
// as the last of `peers` replies is in, as an event-driven router would.
struct CallbackLoop {
  std::mutex mutex;
  std::condition_variable done_cv;
  tp::Writer<tp::ScoreRequest>* writer = nullptr;
  tp::ScoreRequest req;
  int peers = 0, got = 0, remaining = 0, warmup = 0;
  bool done = false;
  Clock::time_point t0;
  std::vector<double> us;

  void send_locked() {
    ++req.request_id;
    got = 0;
    t0 = Clock::now();
    writer->write(req);
  }
  void on_reply(const tp::ScoreReply& r) {
    std::lock_guard<std::mutex> lock(mutex);
    if (done || r.request_id != req.request_id || ++got < peers) return;
    const double dt = std::chrono::duration<double, std::micro>(Clock::now() - t0).count();
    if (warmup > 0) {
      --warmup;
    } else {
      us.push_back(dt);
      --remaining;
    }
    if (remaining == 0) {
      done = true;
      done_cv.notify_all();
      return;
    }
    send_locked();
  }
};

Stats measure_callback(const Setup& s, int domain, int peers, const Options& o) {
  auto loop = std::make_shared<CallbackLoop>();
  tp::ReaderCallbacks<tp::ScoreReply> cb;
  cb.on_data = [loop](const tp::ScoreReply& r, const tp::SampleInfo& i) {
    if (i.valid_data) loop->on_reply(r);
  };
  auto c = connect(s, domain, peers, cb);
  std::unique_lock<std::mutex> lock(loop->mutex);
  loop->writer = &c.writer;
  loop->peers = peers;
  loop->remaining = o.iterations;
  loop->warmup = o.warmup;
  loop->req.router_id = "bench";
  loop->req.request_id = 1000000;
  loop->req.noisy_actions.assign(64, 0.5f);
  loop->req.action_dims = {1, 16, 4};
  loop->send_locked();
  // A lost reply would stall the loop: if no step completes for 1 s, re-send and count it.
  int lost = 0;
  size_t completed = 0;
  int warm = loop->warmup;
  while (!loop->done) {
    loop->done_cv.wait_for(lock, 1s, [&] { return loop->done; });
    const size_t now_completed = loop->us.size();
    if (loop->done || now_completed != completed || loop->warmup != warm) {
      completed = now_completed;
      warm = loop->warmup;
      continue;
    }
    fdp::log::get("transport")
        ->warn("{}: step {} had {} of {} replies after 1 s; re-sending", s.name(),
               loop->req.request_id, loop->got, peers);
    ++lost;
    loop->send_locked();
  }
  auto us = std::move(loop->us);
  loop->writer = nullptr;
  lock.unlock();
  return summarize(std::move(us), lost);
}

std::string load_average() {
  std::ifstream in("/proc/loadavg");
  std::string a, b, c;
  in >> a >> b >> c;
  return a + " " + b + " " + c;
}

std::string cpu_model() {
  std::ifstream in("/proc/cpuinfo");
  std::string line;
  while (std::getline(in, line)) {
    if (line.rfind("model name", 0) == 0) return line.substr(line.find(':') + 2);
  }
  return "unknown";
}

int run(const Options& o) {
  const std::vector<Setup> setups = {
      {tp::Vendor::kFastDds, tp::Vendor::kFastDds},
      {tp::Vendor::kCycloneDds, tp::Vendor::kCycloneDds},
      {tp::Vendor::kFastDds, tp::Vendor::kCycloneDds},
      {tp::Vendor::kCycloneDds, tp::Vendor::kFastDds},
      {tp::Vendor::kFastDds, tp::Vendor::kFastDds, true},
  };
  const std::vector<size_t> sizes = {16, 64, 256, 1024, 4096};
  std::printf(
      "# fdp transport benchmark\n\nCPU: %s, %ld cores online; load average at start "
      "%s; loopback UDP (deploy/dds/*_loopback.xml) unless marked SHM; %d iterations "
      "after %d warm-up, one request in flight.\n\n",
      cpu_model().c_str(), sysconf(_SC_NPROCESSORS_ONLN), load_average().c_str(), o.iterations,
      o.warmup);

  auto want = [&](const char* sec) { return o.sections.find(sec) != std::string::npos; };
  std::vector<Setup> chosen;
  for (const auto& s : setups) {
    if (o.only.empty() || s.name().find(o.only) != std::string::npos) chosen.push_back(s);
  }
  int domain = o.domain;
  uint64_t id = 0;
  if (want("rt")) {
    std::printf("## Round trip (ScoreRequest -> 1 echo peer -> ScoreReply), median / p90 µs\n\n");
    std::printf("| pair (this -> peer) |");
    for (size_t b : sizes) std::printf(" %zu B |", b);
    std::printf("\n|---|");
    for (size_t i = 0; i < sizes.size(); ++i) std::printf("---|");
    std::printf("\n");
    for (const auto& s : chosen) {
      auto c = connect(s, domain++, 1);
      std::printf("| %s |", s.name().c_str());
      for (size_t b : sizes) {
        auto st = measure(c.writer, c.reader, 1, b, o, id);
        std::printf(" %.0f / %.0f%s |", st.median_us, st.p90_us,
                    st.lost ? fmt::format(" ({} lost)", st.lost).c_str() : "");
        std::fflush(stdout);
      }
      std::printf("\n");
    }
  }

  if (want("fanout")) {
    std::printf(
        "\n## Fan-out per denoising step (1 ScoreRequest -> %d echo actors -> %d ScoreReplies; "
        "batch 1 x 16 x 4 floats = 256 B), µs\n\n",
        o.peers, o.peers);
    std::printf("| router -> actors | median | p90 | p99 |\n|---|---|---|---|\n");
    for (const auto& s : chosen) {
      auto c = connect(s, domain++, o.peers);
      auto st = measure(c.writer, c.reader, o.peers, 256, o, id);
      std::printf("| %s | %.0f | %.0f | %.0f |%s\n", s.name().c_str(), st.median_us, st.p90_us,
                  st.p99_us, st.lost ? fmt::format(" {} lost", st.lost).c_str() : "");
      std::fflush(stdout);
    }
  }
  if (want("events")) {
    std::printf(
        "\n## Fan-out, event driven (the reply callback sends the next step's request), "
        "µs\n\n");
    std::printf("| router -> actors | median | p90 | p99 |\n|---|---|---|---|\n");
    for (const auto& s : chosen) {
      auto st = measure_callback(s, domain++, o.peers, o);
      std::printf("| %s | %.0f | %.0f | %.0f |%s\n", s.name().c_str(), st.median_us, st.p90_us,
                  st.p99_us, st.lost ? fmt::format(" {} lost", st.lost).c_str() : "");
      std::fflush(stdout);
    }
  }
  std::printf("\nLoad average at end: %s\n", load_average().c_str());
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  fdp::runtime::prepare_process(argv, {});
  Options o;
  for (int i = 1; i + 1 < argc; i += 2) {
    std::string k = argv[i];
    if (k == "--iterations") {
      o.iterations = std::stoi(argv[i + 1]);
    } else if (k == "--warmup") {
      o.warmup = std::stoi(argv[i + 1]);
    } else if (k == "--domain") {
      o.domain = std::stoi(argv[i + 1]);
    } else if (k == "--sections") {
      o.sections = argv[i + 1];
    } else if (k == "--peers") {
      o.peers = std::stoi(argv[i + 1]);
    } else if (k == "--only") {
      o.only = argv[i + 1];
    } else {
      fdp::log::get("transport")->error("unknown argument {}", k);
      return 2;
    }
  }
  try {
    return run(o);
  } catch (const std::exception& e) {
    fdp::log::get("transport")->error("bench: {}", e.what());
    return 1;
  }
}
