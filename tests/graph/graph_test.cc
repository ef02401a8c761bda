// The distributed graph over real DDS: fdp_router and fdp_actor processes, this process as the
// client. Each test has its own domain id and topic prefix. Domains used here: 100-111,
// 120, 123, 124, 131, 140-141, 196, 207, 211, 214-219.
#include <gtest/gtest.h>
#include <signal.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <random>
#include <set>
#include <thread>

#include "policy/checkpoint.h"
#include "policy/model.h"
#include "policy/policy.h"
#include "policy/single_component.h"
#include "tests/graph/graph_harness.h"
#include "tests/graph/image_request.h"

#ifndef FDP_ROUTER_BIN
#error "FDP_ROUTER_BIN and FDP_ACTOR_BIN must name the executables"
#endif

namespace fdp::testing {
namespace {

using namespace std::chrono_literals;
using tp::Vendor;
using Clock = std::chrono::steady_clock;

const GraphBinaries kBin{FDP_ROUTER_BIN, FDP_ACTOR_BIN};

// One checkpoint (K=4) shared by the tests of this process.
const std::string& checkpoint_k4() {
  static const std::string path = [] {
    auto p = std::filesystem::temp_directory_path() /
             ("fdp_graph_test_" + std::to_string(getpid()) + "_k4.pb");
    write_test_checkpoint(p.string(), 4);
    return p.string();
  }();
  return path;
}

std::string prefix(const std::string& what) { return fmt::format("g{}_{}_", getpid(), what); }

using Records = std::vector<RequestStream::Record>;

// How many records satisfy `pred`.
size_t count_of(const Records& rs, const std::function<bool(const RequestStream::Record&)>& pred) {
  return static_cast<size_t>(std::count_if(rs.begin(), rs.end(), pred));
}

// Waits until 3 replies to requests sent after `since` used all 4 components.
bool all_four_again(RequestStream& stream, Clock::time_point since) {
  return stream.wait_for(
      [&](const Records& rs) {
        return count_of(rs, [&](const auto& r) { return r.sent > since && r.used == 4; }) >= 3;
      },
      std::chrono::seconds(60));
}

// The actor of `source` refused some steps as expired instead of computing them.
void expect_expired_steps(GraphClient& client, const std::string& source) {
  auto s = client.wait_stats(
      source,
      [](const auto& s) { return s.count("expired_requests") && s.at("expired_requests") > 0; },
      std::chrono::seconds(10));
  ASSERT_TRUE(s) << "no statistics from " << source;
  EXPECT_GT(s->at("expired_requests"), 0)
      << "the late steps " << source << " received were computed";
}

// Requests the router served, leaving out the probes of wait_round_trip (bad requests).
double served(const std::map<std::string, double>& s) {
  auto get = [&](const char* k) {
    auto it = s.find(k);
    return it == s.end() ? 0.0 : it->second;
  };
  return get("requests") - get("bad_requests");
}

// In-process reference for one request.
policy::ActResult reference(const std::vector<float>& obs, int64_t rows, uint64_t seed,
                            const policy::ActOptions& o = {}) {
  static auto p = policy::Policy::load(checkpoint_k4());
  policy::Observation ob;
  ob.low_dim = torch::tensor(obs).reshape({rows, 2, 22});
  return p.act(ob, seed, o);
}

void expect_close(const std::vector<float>& got, const torch::Tensor& want, double tol,
                  const std::string& what) {
  auto w = want.contiguous();
  ASSERT_EQ(static_cast<int64_t>(got.size()), w.numel()) << what;
  double worst = 0;
  for (size_t i = 0; i < got.size(); ++i) {
    worst = std::max(worst, std::abs(double(got[i]) - double(w.data_ptr<float>()[i])));
  }
  EXPECT_LE(worst, tol) << what << ": max abs difference " << worst;
}

struct VendorMix {
  Vendor router, actors;
  int domain;
  bool shm = false;  // the Fast DDS processes and client with --dds-shm
};
void PrintTo(const VendorMix& m, std::ostream* os) {
  *os << "router " << tp::to_string(m.router) << ", actors " << tp::to_string(m.actors)
      << (m.shm ? ", shared memory" : "");
}
std::string mix_name(const ::testing::TestParamInfo<VendorMix>& info) {
  auto v = [](Vendor x) { return x == Vendor::kFastDds ? std::string("fast") : "cyclone"; };
  return "router_" + v(info.param.router) + "_actors_" + v(info.param.actors) +
         (info.param.shm ? "_shm" : "");
}

// Fast DDS shared-memory segments (/dev/shm/fastrtps_*, not the ports' fastrtps_port*) that
// process `pid` maps: its own, and that of every peer whose samples it read through one.
int mapped_fastdds_segments(pid_t pid) {
  std::ifstream maps("/proc/" + std::to_string(pid) + "/maps");
  std::set<std::string> segments;
  for (std::string line; std::getline(maps, line);) {
    const auto at = line.find("/dev/shm/fastrtps_");
    if (at != std::string::npos && line.compare(at, 22, "/dev/shm/fastrtps_port") != 0) {
      segments.insert(line.substr(at));
    }
  }
  return static_cast<int>(segments.size());
}

class graph_vendors : public ::testing::TestWithParam<VendorMix> {};

TEST_P(graph_vendors, distributed_equals_in_process) {
  const auto mix = GetParam();
  GraphPlace place{mix.domain, prefix("eq"), mix.router, mix.actors, mix.shm};
  Graph g(kBin, place, checkpoint_k4());
  g.start(4, {"--step-deadline-ms", "5000"});
  // The client speaks the actors' vendor, so mixed graphs cross vendors twice.
  GraphClient client(mix.actors, place.domain, place.prefix, "test-client", "", mix.shm);
  ASSERT_TRUE(client.wait_live(4, 60s)) << "router never reported 4 live components";

  for (uint64_t r = 0; r < 3; ++r) {
    const auto obs = random_observation(100 + r);
    const uint64_t seed = 7 + r;
    auto reply = client.act(obs, {2, 22}, seed);
    ASSERT_TRUE(reply) << "request " << r << " unanswered";
    ASSERT_EQ(reply->status, tp::Status::kOk) << reply->error;
    EXPECT_FALSE(reply->degraded) << reply->error;
    EXPECT_EQ(reply->action_dims, (std::vector<uint32_t>{16, 4}));
    EXPECT_EQ(reply->execute_from, 1u);
    EXPECT_EQ(reply->execute_count, 8u);
    EXPECT_EQ(reply->components_used, (std::vector<uint32_t>{0, 1, 2, 3}));
    auto want = reference(obs, 1, seed);
    expect_close(reply->actions, want.actions, 1e-5, "actions");
    expect_close(reply->weights, want.weights, 1e-6, "weights");
  }
  // Top-k 2: only two components are evaluated, and the answer matches act(top_k=2).
  {
    const auto obs = random_observation(200);
    auto reply = client.act(obs, {2, 22}, 99, /*top_k=*/2);
    ASSERT_TRUE(reply);
    ASSERT_EQ(reply->status, tp::Status::kOk) << reply->error;
    policy::ActOptions o;
    o.top_k = 2;
    auto want = reference(obs, 1, 99, o);
    EXPECT_EQ(reply->components_used.size(), 2u);
    std::vector<uint32_t> used(want.components.begin(), want.components.end());
    EXPECT_EQ(reply->components_used, used);
    EXPECT_FALSE(reply->degraded);
    expect_close(reply->actions, want.actions, 1e-5, "top-k actions");
  }
  // A request carrying a batch of 3 observation histories.
  {
    std::vector<float> obs;
    for (int b = 0; b < 3; ++b) {
      auto o = random_observation(300 + b);
      obs.insert(obs.end(), o.begin(), o.end());
    }
    auto reply = client.act(obs, {3, 2, 22}, 5);
    ASSERT_TRUE(reply);
    ASSERT_EQ(reply->status, tp::Status::kOk) << reply->error;
    EXPECT_EQ(reply->action_dims, (std::vector<uint32_t>{3, 16, 4}));
    expect_close(reply->actions, reference(obs, 3, 5).actions, 1e-5, "batched actions");
  }
  // With --dds-shm on both sides the router read the four actors' replies and the client's
  // requests through shared memory; UDP only, or a Cyclone side, maps nothing.
  const int peers = mix.shm && mix.router == Vendor::kFastDds && mix.actors == Vendor::kFastDds
                        ? 1 + 4 + 1
                        : (mix.shm && mix.router == Vendor::kFastDds ? 1 : 0);
  EXPECT_EQ(mapped_fastdds_segments(g.router()->pid()), peers);
}

// An image policy through the graph: the request carries the RGB history, the router encodes it
// once and the actors see only the conditioning; the answer is the in-process one. A frame of
// the wrong size is refused by name.
class graph_images : public ::testing::TestWithParam<Vendor> {};

TEST_P(graph_images, an_image_policy_answers_as_in_process) {
  const Vendor vendor = GetParam();
  constexpr int64_t kSide = 12;
  static const std::string ckpt = [] {
    auto p = std::filesystem::temp_directory_path() /
             ("fdp_graph_test_" + std::to_string(getpid()) + "_image.pb");
    write_test_checkpoint(p.string(), 2, 3, 32, kSide);
    return p.string();
  }();
  GraphPlace place{vendor == Vendor::kFastDds ? 140 : 141, prefix("img"), vendor, vendor};
  Graph g(kBin, place, ckpt);
  g.start(2, {"--step-deadline-ms", "5000"});
  GraphClient client(vendor, place.domain, place.prefix);
  ASSERT_TRUE(client.wait_live(2, 60s));
  auto in_process = policy::Policy::load(ckpt);
  for (uint64_t r = 0; r < 2; ++r) {
    const auto req = random_image_request(500 + r, static_cast<unsigned>(r), kSide, 21 + r);
    const uint64_t id = client.send(req);
    auto reply = client.wait_reply(id, 20s);
    ASSERT_TRUE(reply) << "request " << r << " unanswered";
    ASSERT_EQ(reply->status, tp::Status::kOk) << reply->error;
    EXPECT_FALSE(reply->degraded) << reply->error;
    const auto ob = in_process_observation(req);
    expect_close(reply->actions, in_process.act(ob, req.seed).actions, 1e-5, "image actions");
  }
  tp::ActionRequest bad;
  bad.observation = random_observation(600);
  bad.observation_dims = {2, 22};
  bad.image.assign(2 * 10 * 10 * 3, 0);
  bad.image_dims = {2, 10, 10, 3};
  auto reply = client.wait_reply(client.send(bad), 20s);
  ASSERT_TRUE(reply);
  EXPECT_EQ(reply->status, tp::Status::kBadRequest);
  EXPECT_NE(reply->error.find("image_dims [2,10,10,3]"), std::string::npos) << reply->error;
}

INSTANTIATE_TEST_SUITE_P(vendors, graph_images,
                         ::testing::Values(Vendor::kFastDds, Vendor::kCycloneDds),
                         [](const ::testing::TestParamInfo<Vendor>& info) {
                           return std::string(info.param == Vendor::kFastDds ? "fast" : "cyclone");
                         });

// Iteration-level batching over real DDS: requests sent while a batch is in its denoising steps
// join it at its next step (each row at its own timestep), and every answer is still the
// in-process one, under DDIM and DDPM, a top-2 request among them. The actors hold each reply
// 40 ms, so the first request is surely in flight when the others arrive. With --no-join they
// wait for it instead, with the same answers.
struct JoinCase {
  bool ddpm, join;
  int domain;
};
void PrintTo(const JoinCase& c, std::ostream* os) {
  *os << (c.ddpm ? "DDPM" : "DDIM") << (c.join ? ", joins" : ", --no-join") << ", domain "
      << c.domain;
}
class graph_joins : public ::testing::TestWithParam<JoinCase> {};

TEST_P(graph_joins, requests_sent_during_a_batch_answer_as_in_process) {
  const auto jc = GetParam();
  GraphPlace place{jc.domain, prefix(fmt::format("join{}", jc.domain)), Vendor::kCycloneDds,
                   Vendor::kCycloneDds};
  Graph g(kBin, place, checkpoint_k4());
  std::vector<std::string> args{"--step-deadline-ms", "5000"};
  if (jc.ddpm) args.push_back("--ddpm");
  if (!jc.join) args.push_back("--no-join");
  g.start(4, args);
  GraphClient client(Vendor::kCycloneDds, place.domain, place.prefix);
  ASSERT_TRUE(client.wait_live(4, 60s));
  auto control = client.participant().create_writer<tp::ControlCommand>();
  ASSERT_TRUE(control.wait_for_matched(4, 20s));
  for (uint32_t i = 0; i < 4; ++i) {
    tp::ControlCommand c;
    c.command_id = 10 + i;
    c.sender_id = "test";
    c.command = tp::Command::kCustom;
    c.component_index = i;
    c.argument = "inject-delay-ms=40";
    control.write(c);
  }
  // The delay holds once a request takes its ten steps' worth of it.
  const auto delayed_by = Clock::now() + 30s;
  for (bool slow = false; !slow;) {
    ASSERT_LT(Clock::now(), delayed_by) << "the actors' injected delay never showed";
    const auto t0 = Clock::now();
    auto r = client.act(random_observation(1), {2, 22}, 1, 0, 0, 30s);
    ASSERT_TRUE(r && r->status == tp::Status::kOk);
    slow = Clock::now() - t0 >= 400ms;
  }
  const auto before = client.stats("router");
  const double joined_before =
      before && before->count("joined_in_flight") ? before->at("joined_in_flight") : 0.0;

  struct Sent {
    std::vector<float> obs;
    uint64_t seed, id;
    uint32_t top_k;
  };
  std::vector<Sent> sent;
  for (uint32_t r = 0; r < 3; ++r) {
    tp::ActionRequest req;
    req.observation = random_observation(500 + r);
    req.observation_dims = {2, 22};
    req.seed = 40 + r;
    req.top_k = r == 1 ? 2 : 0;
    sent.push_back({req.observation, req.seed, client.send(req), req.top_k});
    std::this_thread::sleep_for(120ms);  // three of the first request's ten steps
  }
  for (const auto& s : sent) {
    auto reply = client.wait_reply(s.id, 30s);
    ASSERT_TRUE(reply) << "request with seed " << s.seed << " unanswered";
    ASSERT_EQ(reply->status, tp::Status::kOk) << reply->error;
    EXPECT_FALSE(reply->degraded) << reply->error;
    policy::ActOptions o;
    o.ddpm = jc.ddpm;
    o.top_k = s.top_k;
    auto want = reference(s.obs, 1, s.seed, o);
    EXPECT_EQ(reply->components_used.size(), s.top_k ? 2u : 4u);
    expect_close(reply->actions, want.actions, 1e-5, fmt::format("actions, seed {}", s.seed));
    expect_close(reply->weights, want.weights, 1e-6, fmt::format("weights, seed {}", s.seed));
  }
  auto st = client.wait_stats(
      "router",
      [&](const auto& s) {
        return s.count("joined_in_flight") &&
               (!jc.join || s.at("joined_in_flight") >= joined_before + 2);
      },
      10s);
  ASSERT_TRUE(st) << "no router statistics";
  if (jc.join) {
    EXPECT_GE(st->at("joined_in_flight") - joined_before, 2) << "the requests did not join";
  } else {
    EXPECT_EQ(st->at("joined_in_flight"), 0);
  }
}

INSTANTIATE_TEST_SUITE_P(cases, graph_joins,
                         ::testing::Values(JoinCase{false, true, 218}, JoinCase{true, true, 219},
                                           JoinCase{false, false, 196}),
                         [](const ::testing::TestParamInfo<JoinCase>& info) {
                           return std::string(info.param.ddpm ? "ddpm" : "ddim") +
                                  (info.param.join ? "_joined" : "_no_join");
                         });

INSTANTIATE_TEST_SUITE_P(mixes, graph_vendors,
                         ::testing::Values(VendorMix{Vendor::kFastDds, Vendor::kFastDds, 100},
                                           VendorMix{Vendor::kCycloneDds, Vendor::kCycloneDds, 101},
                                           VendorMix{Vendor::kFastDds, Vendor::kCycloneDds, 102},
                                           VendorMix{Vendor::kCycloneDds, Vendor::kFastDds, 103},
                                           VendorMix{Vendor::kFastDds, Vendor::kFastDds, 105, true},
                                           VendorMix{Vendor::kFastDds, Vendor::kCycloneDds, 124,
                                                     true}),
                         mix_name);

TEST(graph, actor_killed_then_restarted) {
  GraphPlace place{104, prefix("kill"), Vendor::kCycloneDds, Vendor::kCycloneDds};
  Graph g(kBin, place, checkpoint_k4());
  // A deadline no live actor misses on a busy machine; the killed one misses it every time.
  g.start(4, {"--step-deadline-ms", "1000"});
  GraphClient client(Vendor::kCycloneDds, place.domain, place.prefix);
  ASSERT_TRUE(client.wait_live(4, 60s));
  RequestStream stream(client);
  ASSERT_TRUE(stream.wait_for([](const Records& rs) { return rs.size() >= 5; }, 60s))
      << "5 replies before the kill";
  const auto killed = Clock::now();
  g.kill_actor(2, SIGKILL);
  // The router drops the dead actor (participant lease 2 s, then liveliness), and replies to
  // requests sent well after the kill go without it.
  ASSERT_TRUE(client.wait_live(3, 60s)) << "the router never dropped the killed actor";
  ASSERT_TRUE(stream.wait_for(
      [&](const Records& rs) {
        return count_of(rs, [&](const auto& r) { return r.sent > killed + 1500ms; }) >= 5;
      },
      60s))
      << "5 replies to requests sent 1.5 s after the kill";
  const auto restarted = Clock::now();
  g.start_actor(2);
  ASSERT_TRUE(client.wait_live(4, 60s)) << "the restarted actor was not taken back";
  const auto back = Clock::now();
  ASSERT_TRUE(stream.wait_for(
      [&](const Records& rs) {
        return count_of(rs, [&](const auto& r) { return r.sent > back; }) >= 3;
      },
      60s))
      << "3 replies to requests sent after the router took the actor back";
  stream.finish();

  const auto records = stream.snapshot();
  size_t before = 0, after_kill = 0, full_after_restart = 0;
  for (const auto& r : records) {
    EXPECT_TRUE(r.ok) << "a request failed: " << r.error;
    if (r.answered < killed) {
      ++before;
      EXPECT_FALSE(r.degraded) << r.error;
      EXPECT_EQ(r.used, 4u);
    } else if (r.sent > killed + 1500ms && r.answered < restarted) {
      // Within ~1.5 s of the kill every reply says it went without component 2.
      ++after_kill;
      EXPECT_TRUE(r.degraded);
      EXPECT_EQ(r.used, 3u);
    }
  }
  // The last replies (sent after the router took the actor back) use all four components again.
  for (size_t i = records.size() - 3; i < records.size(); ++i) {
    EXPECT_GT(records[i].sent, back);
    EXPECT_FALSE(records[i].degraded) << records[i].error;
    EXPECT_EQ(records[i].used, 4u);
    full_after_restart += records[i].used == 4u;
  }
  EXPECT_GE(before, 5u);
  EXPECT_GE(after_kill, 5u);
  EXPECT_EQ(full_after_restart, 3u);
}

TEST(graph, a_slow_actor_costs_one_missed_step_then_is_probed_and_readmitted) {
  GraphPlace place{207, prefix("slow"), Vendor::kCycloneDds, Vendor::kCycloneDds};
  Graph g(kBin, place, checkpoint_k4());
  g.start(4, {"--step-deadline-ms", "400"});
  GraphClient client(Vendor::kCycloneDds, place.domain, place.prefix);
  ASSERT_TRUE(client.wait_live(4, 60s));
  auto control = client.participant().create_writer<tp::ControlCommand>();
  ASSERT_TRUE(control.wait_for_matched(4, 20s));
  auto delay_actor_2 = [&](int ms, uint64_t id) {
    tp::ControlCommand c;
    c.command_id = id;
    c.sender_id = "test";
    c.command = tp::Command::kCustom;
    c.component_index = 2;
    c.argument = fmt::format("inject-delay-ms={}", ms);
    control.write(c);
  };
  RequestStream stream(client);
  ASSERT_TRUE(stream.wait_for([](const Records& rs) { return rs.size() >= 3; }, 60s));

  // Actor 2 stays alive (its liveliness holds) but answers 2 s late.
  delay_actor_2(2000, 1);
  const auto slow = Clock::now();
  ASSERT_TRUE(stream.wait_for(
      [&](const Records& rs) {
        return count_of(rs, [&](const auto& r) { return r.sent > slow + 1s; }) >= 10;
      },
      60s));
  // One missed step, then the quarantine keeps every later batch from waiting for it.
  auto s = client.wait_stats(
      "router", [](const auto& s) { return s.count("quarantined") && s.at("quarantined") == 1; },
      10s);
  ASSERT_TRUE(s) << "no router statistics";
  EXPECT_EQ(s->at("quarantined"), 1);
  EXPECT_EQ(s->at("missed_deadlines"), 1) << "a slow actor cost more than one missed step";
  for (const auto& r : stream.snapshot()) {
    if (r.sent < slow + 1s) continue;
    EXPECT_TRUE(r.ok) << r.error;
    EXPECT_TRUE(r.degraded);
    EXPECT_EQ(r.used, 3u);
    EXPECT_NE(r.error.find("quarantined"), std::string::npos) << r.error;
  }
  // Fast again: a probe answers in time and the component is used again.
  delay_actor_2(0, 2);
  const auto fast = Clock::now();
  ASSERT_TRUE(all_four_again(stream, fast)) << "the readmitted component was not used again";
  stream.finish();
  // What it received while held was not computed: those steps had expired.
  expect_expired_steps(client, "actor2");
  auto back = client.wait_stats(
      "router", [](const auto& s) { return s.count("quarantined") && s.at("quarantined") == 0; },
      10s);
  ASSERT_TRUE(back);
  EXPECT_EQ(back->at("quarantined"), 0);
  EXPECT_EQ(back->at("missed_deadlines"), 1);
}

// Stopped (SIGSTOP) rather than slow: the actor's middleware threads stop too, so it neither
// answers nor acknowledges nor asserts its liveliness. The router must not block on it (its
// writers stop hearing acknowledgements from that reader), pays one missed step, and takes the
// component back once the process continues; what the actor received meanwhile has expired.
// `stale_steps_delivered`: Cyclone DDS hands the continued actor the steps sent while it was
// stopped (they are then refused as expired); Fast DDS drops them (observed, not a contract).
void stopped_actor_case(Vendor vendor, int domain, bool stale_steps_delivered) {
  GraphPlace place{domain, prefix("stopped"), vendor, vendor};
  Graph g(kBin, place, checkpoint_k4());
  const auto step_deadline = 400ms;
  g.start(4, {"--step-deadline-ms", std::to_string(step_deadline.count())});
  GraphClient client(vendor, place.domain, place.prefix);
  ASSERT_TRUE(client.wait_live(4, 60s));
  RequestStream stream(client);
  ASSERT_TRUE(stream.wait_for([](const Records& rs) { return rs.size() >= 3; }, 60s));

  const auto stopped = Clock::now();
  g.actor(2)->kill(SIGSTOP);
  ASSERT_TRUE(stream.wait_for(
      [&](const Records& rs) {
        return count_of(rs, [&](const auto& r) { return r.sent > stopped + 1s; }) >= 10;
      },
      60s))
      << "10 replies to requests sent 1 s after the stop";
  auto s = client.wait_stats(
      "router",
      [](const auto& s) { return s.count("missed_deadlines") && s.at("missed_deadlines") > 0; },
      10s);
  ASSERT_TRUE(s) << "no router statistics";
  EXPECT_EQ(s->at("missed_deadlines"), 1) << "a stopped actor cost more than one missed step";
  size_t waited = 0;
  for (const auto& r : stream.snapshot()) {
    if (r.answered < stopped) continue;
    EXPECT_TRUE(r.ok) << r.error;
    waited += r.answered - r.sent >= step_deadline;
    if (r.sent > stopped + 1s) {
      EXPECT_TRUE(r.degraded);
      EXPECT_EQ(r.used, 3u);
    }
  }
  EXPECT_LE(waited, 1u) << "more than one request waited out the step deadline";

  const auto continued = Clock::now();
  g.actor(2)->kill(SIGCONT);
  ASSERT_TRUE(all_four_again(stream, continued))
      << "the continued actor's component was not used again";
  stream.finish();
  for (const auto& r : stream.snapshot()) EXPECT_TRUE(r.ok) << r.error;
  if (stale_steps_delivered) expect_expired_steps(client, "actor2");
}

TEST(graph, a_stopped_actor_costs_one_missed_step_then_is_taken_back_cyclone) {
  stopped_actor_case(Vendor::kCycloneDds, 214, true);
}

TEST(graph, a_stopped_actor_costs_one_missed_step_then_is_taken_back_fastdds) {
  stopped_actor_case(Vendor::kFastDds, 215, false);
}

// A router stopped for longer than the participant lease loses every actor's liveliness; once
// continued it serves with all of them again (Cyclone revives their announcements only when they
// publish them again: every actor does so with its statistics).
TEST(graph, a_stopped_router_serves_with_every_component_once_continued) {
  GraphPlace place{217, prefix("stoppedrouter"), Vendor::kCycloneDds, Vendor::kCycloneDds};
  Graph g(kBin, place, checkpoint_k4());
  g.start(4);
  GraphClient client(Vendor::kCycloneDds, place.domain, place.prefix);
  ASSERT_TRUE(client.wait_live(4, 60s));
  auto before = client.act(random_observation(1), {2, 22}, 1);
  ASSERT_TRUE(before);
  EXPECT_EQ(before->components_used.size(), 4u);
  g.router()->kill(SIGSTOP);
  std::this_thread::sleep_for(4s);  // twice the lease
  g.router()->kill(SIGCONT);
  const auto until = Clock::now() + 30s;
  std::optional<tp::ActionReply> full;
  while (!full && Clock::now() < until) {
    auto r = client.act(random_observation(2), {2, 22}, 2, 0, 0, 5s);
    if (r && r->status == tp::Status::kOk && r->components_used.size() == 4u)
      full = r;
    else
      std::this_thread::sleep_for(200ms);
  }
  ASSERT_TRUE(full) << "no reply with all 4 components within 30 s of SIGCONT";
  EXPECT_FALSE(full->degraded) << full->error;
}

// A second router on a running graph's domain and prefix exits 2, `tries` times in a row; the
// first keeps serving, and on another prefix a router starts as usual. Before the router gave
// discovery a grace period, a second Fast DDS router with a small checkpoint started beside the
// first in 2 of 6 tries (its checkpoint loaded before the endpoints matched).
void second_router_case(Vendor vendor, int domain, int tries) {
  GraphPlace place{domain, prefix("tworouters"), vendor, vendor};
  Graph g(kBin, place, checkpoint_k4());
  g.start(2);
  GraphClient client(vendor, place.domain, place.prefix);
  ASSERT_TRUE(client.wait_live(2, 60s));
  const std::string dds = tp::to_string(vendor);
  for (int i = 0; i < tries; ++i) {
    ChildProcess second({FDP_ROUTER_BIN, "--checkpoint", checkpoint_k4(), "--dds", dds, "--domain",
                         std::to_string(place.domain), "--topic-prefix", place.prefix});
    auto status = second.wait(30s);
    ASSERT_TRUE(status) << "try " << i << ": the second router did not exit";
    EXPECT_TRUE(WIFEXITED(*status) && WEXITSTATUS(*status) == 2)
        << "try " << i << ": status " << *status;
  }
  auto reply = client.act(random_observation(9), {2, 22}, 9);
  ASSERT_TRUE(reply);
  EXPECT_EQ(reply->status, tp::Status::kOk) << reply->error;
  ChildProcess other({FDP_ROUTER_BIN, "--checkpoint", checkpoint_k4(), "--dds", dds, "--domain",
                      std::to_string(place.domain), "--topic-prefix", place.prefix + "other_"});
  const auto until = Clock::now() + 60s;
  bool ready = false;
  while (!ready && Clock::now() < until) {
    auto line = other.read_line(1s);
    ready = line && line->rfind("ready ", 0) == 0;
  }
  EXPECT_TRUE(ready) << "a router on another prefix did not start";
  other.kill(SIGTERM);
  other.wait(20s);
}

TEST(graph, a_second_router_on_the_same_domain_and_prefix_refuses_to_start) {
  second_router_case(Vendor::kCycloneDds, 211, 1);
}

TEST(graph, a_second_fastdds_router_refuses_to_start_however_fast_its_checkpoint_loads) {
  second_router_case(Vendor::kFastDds, 216, 4);
}

TEST(graph, actor_added_while_streaming) {
  GraphPlace place{106, prefix("hotadd"), Vendor::kCycloneDds, Vendor::kFastDds};
  Graph g(kBin, place, checkpoint_k4());
  g.start(3, {"--step-deadline-ms", "1000"});
  GraphClient client(Vendor::kCycloneDds, place.domain, place.prefix);
  ASSERT_TRUE(client.wait_live(3, 60s));
  RequestStream stream(client);
  ASSERT_TRUE(stream.wait_for([](const Records& rs) { return rs.size() >= 3; }, 60s))
      << "3 replies before the fourth actor starts";
  g.start_actor(3);
  ASSERT_TRUE(client.wait_live(4, 60s));
  const auto added = Clock::now();
  ASSERT_TRUE(stream.wait_for(
      [&](const Records& rs) {
        return count_of(rs, [&](const auto& r) { return r.sent > added; }) >= 3;
      },
      60s))
      << "3 replies to requests sent after the router reported 4 live components";
  stream.finish();
  const auto records = stream.snapshot();
  size_t with3 = 0, with4 = 0;
  for (const auto& r : records) {
    EXPECT_TRUE(r.ok) << r.error;
    if (r.used == 3) {
      ++with3;
      EXPECT_TRUE(r.degraded);
    }
    if (r.sent > added) {
      EXPECT_EQ(r.used, 4u);
      EXPECT_FALSE(r.degraded);
      ++with4;
    }
  }
  EXPECT_GE(with3, 3u);
  EXPECT_GE(with4, 3u);
}

// A misbehaving "actor" in this process claims component 3 and answers with invalid replies.
TEST(graph, malformed_replies_are_dropped_and_counted) {
  GraphPlace place{107, prefix("rogue"), Vendor::kFastDds, Vendor::kCycloneDds};
  Graph g(kBin, place, checkpoint_k4());
  // The rogue never answers validly, so every request waits this long once; long enough that a
  // genuine actor on a loaded 2-core machine never misses it (a miss would degrade the reply).
  g.start(3, {"--step-deadline-ms", "1000"});

  auto component = policy::load_component(checkpoint_k4(), 3);
  tp::ParticipantOptions o;
  o.topic_prefix = place.prefix;
  auto rogue = tp::make_participant(Vendor::kCycloneDds, place.domain, o);
  auto announce = rogue->create_writer<tp::ComponentAnnouncement>();
  auto replies = rogue->create_writer<tp::ScoreReply>();
  std::atomic<int> kind{0};
  tp::ReaderCallbacks<tp::ScoreRequest> cb;
  cb.on_data = [&](const tp::ScoreRequest& r, const tp::SampleInfo&) {
    // Like an actor, it answers only requests that target it: step 0 of each batch (the router
    // leaves it out after that), so each request meets the next kind of bad reply.
    if (std::find(r.target_components.begin(), r.target_components.end(), 3u) ==
        r.target_components.end())
      return;
    tp::ScoreReply reply;
    reply.router_id = r.router_id;
    reply.request_id = r.request_id;
    reply.step_index = r.step_index;
    reply.component_index = 3;
    reply.parameter_version = 5;
    if (tp::is_readiness_ping(r)) {  // answered as an actor does: the path works
      replies.write(reply);
      return;
    }
    reply.eps.assign(r.noisy_actions.size(), 0.1f);
    reply.eps_dims = r.action_dims;
    switch (kind++ % 4) {
      case 0:  // wrong length
        reply.eps.pop_back();
        break;
      case 1:  // NaN
        reply.eps[3] = std::nanf("");
        break;
      case 2:  // a component nobody asked for
        reply.component_index = 9;
        break;
      case 3:  // older than announced
        reply.parameter_version = 4;
        break;
    }
    replies.write(reply);
  };
  auto requests = rogue->create_reader<tp::ScoreRequest>(cb);
  tp::ComponentAnnouncement a;
  a.component_index = 3;
  a.architecture_hash = component.architecture_hash;
  a.parameter_version = 5;
  a.state = tp::ComponentState::kServing;
  a.actor_id = "rogue";
  announce.write(a);

  GraphClient client(Vendor::kFastDds, place.domain, place.prefix);
  ASSERT_TRUE(client.wait_live(4, 60s));
  policy::ActOptions without3;
  without3.mask = {3};
  for (uint64_t r = 0; r < 6; ++r) {
    const auto obs = random_observation(400 + r);
    auto reply = client.act(obs, {2, 22}, r);
    ASSERT_TRUE(reply) << "request " << r << " unanswered";
    ASSERT_EQ(reply->status, tp::Status::kOk) << reply->error;
    EXPECT_TRUE(reply->degraded);
    EXPECT_EQ(reply->components_used, (std::vector<uint32_t>{0, 1, 2}));
    // Component 3 never contributed: the answer is the policy's with 3 lesioned.
    expect_close(reply->actions, reference(obs, 1, r, without3).actions, 1e-5, "actions");
  }
  auto s = client.wait_stats(
      "router",
      [](const auto& m) {
        for (const char* k : {"replies_ok", "drops_wrong_length", "drops_non_finite",
                              "drops_unknown_component", "drops_stale_version"}) {
          if (!m.count(k)) return false;
        }
        return m.at("replies_ok") >= 6 && m.at("drops_wrong_length") >= 1 &&
               m.at("drops_non_finite") >= 1 && m.at("drops_unknown_component") >= 1 &&
               m.at("drops_stale_version") >= 1;
      },
      20s);
  ASSERT_TRUE(s) << "no router statistics";
  EXPECT_GE((*s)["drops_wrong_length"], 1);
  EXPECT_GE((*s)["drops_non_finite"], 1);
  EXPECT_GE((*s)["drops_unknown_component"], 1);
  EXPECT_GE((*s)["drops_stale_version"], 1);
  EXPECT_EQ((*s)["failed"], 0);
  EXPECT_EQ((*s)["replies_ok"], 6);
}

// A well-formed score request for one chunk of checkpoint_k4's components.
tp::ScoreRequest score_request(const std::string& router_id, uint64_t id) {
  static const auto shape = policy::component_shape(policy::Policy::load(checkpoint_k4()).config());
  tp::ScoreRequest r;
  r.router_id = router_id;
  r.request_id = id;
  r.timestep = 50;
  r.noisy_actions.assign(16 * 4, 0.2f);
  r.action_dims = {1, 16, 4};
  r.conditioning.assign(shape.cond_dim, 0.1f);
  r.conditioning_dims = {1, static_cast<uint32_t>(shape.cond_dim)};
  return r;
}

TEST(graph, malformed_requests_get_error_replies) {
  GraphPlace place{108, prefix("badreq"), Vendor::kCycloneDds, Vendor::kCycloneDds};
  Graph g(kBin, place, checkpoint_k4());
  g.start_router();
  g.start_actor(0);
  GraphClient client(Vendor::kCycloneDds, place.domain, place.prefix);
  ASSERT_TRUE(client.wait_live(1, 60s));

  auto bad_dims = client.act(std::vector<float>(21 * 2, 0.f), {2, 21}, 1);
  ASSERT_TRUE(bad_dims);
  EXPECT_EQ(bad_dims->status, tp::Status::kBadRequest);
  EXPECT_NE(bad_dims->error.find("observation_dims [2,21]"), std::string::npos) << bad_dims->error;
  auto short_obs = client.act(std::vector<float>(40, 0.f), {2, 22}, 1);
  ASSERT_TRUE(short_obs);
  EXPECT_EQ(short_obs->status, tp::Status::kBadRequest);
  EXPECT_NE(short_obs->error.find("40 values"), std::string::npos) << short_obs->error;
  auto nan_obs = random_observation(1);
  nan_obs[30] = std::nanf("");
  auto nan_reply = client.act(nan_obs, {2, 22}, 1);
  ASSERT_TRUE(nan_reply);
  EXPECT_EQ(nan_reply->status, tp::Status::kBadRequest);
  EXPECT_NE(nan_reply->error.find("value 30"), std::string::npos) << nan_reply->error;
  // Still serving, degraded (only component 0 of 4 is live).
  auto good = client.act(random_observation(2), {2, 22}, 1);
  ASSERT_TRUE(good);
  EXPECT_EQ(good->status, tp::Status::kOk) << good->error;
  EXPECT_TRUE(good->degraded);
  EXPECT_EQ(good->components_used, (std::vector<uint32_t>{0}));

  // The actor answers malformed score requests with an error status, then good ones again.
  auto& p = client.participant();
  auto score_requests = p.create_writer<tp::ScoreRequest>();
  auto score_replies = p.create_reader<tp::ScoreReply>();
  ASSERT_TRUE(score_requests.wait_for_matched(1, 20s));  // the actor
  auto make = [](uint64_t id) { return score_request("test", id); };
  auto expect_reply = [&](uint64_t id, tp::Status status, const std::string& text) {
    const auto until = Clock::now() + 10s;
    while (Clock::now() < until) {
      auto s = score_replies.take_wait(100ms);
      if (!s || s->data.router_id != "test" || s->data.request_id != id) continue;
      EXPECT_EQ(s->data.status, status) << s->data.error;
      EXPECT_NE(s->data.error.find(text), std::string::npos) << s->data.error;
      return;
    }
    ADD_FAILURE() << "no score reply to request " << id;
  };
  auto wrong_length = make(1);
  wrong_length.noisy_actions.pop_back();
  score_requests.write(wrong_length);
  expect_reply(1, tp::Status::kBadRequest, "63 values");
  auto unknown_step = make(2);
  unknown_step.timestep = 100;
  score_requests.write(unknown_step);
  expect_reply(2, tp::Status::kBadRequest, "timestep 100");
  score_requests.write(make(3));
  expect_reply(3, tp::Status::kOk, "");
}

// A peer may invent a new id, host or component index for every sample, of any length. The
// router and the actor used to keep each: a queued request's client id, an actor's record of
// every router id it saw, a registry entry per announced index (Cyclone's readers kept an
// instance per index too). Now oversized ids are refused by name, indices from
// transport::kMaxComponents on never reach the router (its reader takes only keys below its
// instance limit), oversized announcements are ignored and counted, and the graph keeps serving.
TEST(graph, invented_ids_and_component_indices_are_refused_while_serving) {
  GraphPlace place{131, prefix("badid"), Vendor::kCycloneDds, Vendor::kCycloneDds};
  Graph g(kBin, place, checkpoint_k4());
  g.start_router();
  g.start_actor(0);
  GraphClient client(Vendor::kCycloneDds, place.domain, place.prefix);
  ASSERT_TRUE(client.wait_live(1, 60s));

  const std::string long_id(tp::kMaxIdBytes + 1, 'x');
  GraphClient hostile(Vendor::kCycloneDds, place.domain, place.prefix, long_id);
  ASSERT_TRUE(hostile.wait_round_trip(30s));
  auto refused = hostile.act(random_observation(1), {2, 22}, 1);
  ASSERT_TRUE(refused) << "a request with a " << long_id.size() << "-byte client id unanswered";
  EXPECT_EQ(refused->status, tp::Status::kBadRequest);
  EXPECT_NE(refused->error.find("client_id has 257 bytes, at most 256"), std::string::npos)
      << refused->error;

  auto& p = client.participant();
  auto announce = p.create_writer<tp::ComponentAnnouncement>();
  tp::ComponentAnnouncement far;
  far.component_index = tp::kMaxComponents;  // one past the last index kept
  far.state = tp::ComponentState::kServing;
  far.actor_id = "hostile";
  announce.write(far);
  tp::ComponentAnnouncement long_host = far;
  long_host.component_index = 1;
  long_host.host = long_id;
  announce.write(long_host);
  auto s = client.wait_stats(
      "router",
      [](const auto& m) {
        return m.count("announcements_refused") && m.at("announcements_refused") >= 1;
      },
      20s);
  ASSERT_TRUE(s);
  // The far index, written first by the same writer, was filtered before the router saw it.
  EXPECT_EQ(s->at("announcements_refused"), 1);
  EXPECT_EQ(s->at("live_components"), 1);  // component 1 with the long host is not used
  EXPECT_GE(s->at("refused_bad_id"), 2);   // wait_round_trip's probes and the request

  auto score_requests = p.create_writer<tp::ScoreRequest>();
  auto score_replies = p.create_reader<tp::ScoreReply>();
  ASSERT_TRUE(score_requests.wait_for_matched(1, 20s));  // the actor
  score_requests.write(score_request(long_id, 7));       // well formed but for its router id
  bool answered = false;
  for (const auto until = Clock::now() + 10s; Clock::now() < until && !answered;) {
    auto reply = score_replies.take_wait(100ms);
    if (!reply || reply->data.request_id != 7 || reply->data.router_id != long_id) continue;
    answered = true;
    EXPECT_EQ(reply->data.status, tp::Status::kBadRequest);
    EXPECT_NE(reply->data.error.find("router_id has 257 bytes"), std::string::npos)
        << reply->data.error;
  }
  EXPECT_TRUE(answered) << "no score reply to the request with a long router id";

  auto good = client.act(random_observation(2), {2, 22}, 1);
  ASSERT_TRUE(good);
  EXPECT_EQ(good->status, tp::Status::kOk) << good->error;
  EXPECT_EQ(good->components_used, (std::vector<uint32_t>{0}));
}

// Sends `n` requests at once (observations from `seed0` on); `deadlines` maps a request's
// position to its deadline_us. Returns the request ids in order.
std::vector<uint64_t> send_burst(GraphClient& client, int n, uint64_t seed0,
                                 const std::map<int, uint32_t>& deadlines = {}) {
  std::vector<uint64_t> ids;
  for (int i = 0; i < n; ++i) {
    tp::ActionRequest r;
    r.observation = random_observation(seed0 + i);
    r.observation_dims = {2, 22};
    r.seed = i;
    if (auto it = deadlines.find(i); it != deadlines.end()) r.deadline_us = it->second;
    ids.push_back(client.send(r));
  }
  return ids;
}

// A client with a tiny time budget gets kDeadlineExceeded for its own request only. A burst puts
// it in one batch with others: the batch used to take its most urgent request's deadline, so
// every step gave the actors no time, every component was dropped and every request batched
// with it failed.
TEST(graph, a_tiny_deadline_fails_only_its_own_request) {
  GraphPlace place{120, prefix("deadline"), Vendor::kCycloneDds, Vendor::kCycloneDds};
  Graph g(kBin, place, checkpoint_k4());
  // A step deadline no actor misses under ctest -j2 (a miss would degrade, then quarantine):
  // this test is about request deadlines.
  g.start(4, {"--step-deadline-ms", "2000"});
  GraphClient client(Vendor::kCycloneDds, place.domain, place.prefix);
  ASSERT_TRUE(client.wait_live(4, 60s));
  const auto ids = send_burst(client, 9, 500, {{3, 1}});
  const uint64_t tiny = ids[3];
  for (auto id : ids) {
    auto reply = client.wait_reply(id, 60s);
    ASSERT_TRUE(reply) << "request " << id << " unanswered";
    if (id == tiny) {
      EXPECT_EQ(reply->status, tp::Status::kDeadlineExceeded) << reply->error;
      EXPECT_NE(reply->error.find("deadline of 1 us passed before it was served"),
                std::string::npos)
          << reply->error;
    } else {
      EXPECT_EQ(reply->status, tp::Status::kOk) << "request " << id << ": " << reply->error;
      EXPECT_FALSE(reply->degraded) << "request " << id << ": " << reply->error;
    }
  }
  auto s = client.wait_stats(
      "router", [](const auto& m) { return m.count("expired_requests") && m.at("requests") >= 8; },
      20s);
  ASSERT_TRUE(s) << "no router statistics";
  EXPECT_EQ((*s)["expired_requests"], 1);
  EXPECT_EQ((*s)["missed_deadlines"], 0);
}

// A flood larger than --max-queue is refused at once with a named error instead of queueing
// without bound; everything admitted is served, and every request gets exactly one answer.
TEST(graph, a_full_queue_refuses_with_a_named_error) {
  GraphPlace place{123, prefix("queue"), Vendor::kCycloneDds, Vendor::kCycloneDds};
  Graph g(kBin, place, checkpoint_k4());
  g.start(4, {"--max-queue", "2"});
  GraphClient client(Vendor::kCycloneDds, place.domain, place.prefix);
  ASSERT_TRUE(client.wait_live(4, 60s));
  const auto ids = send_burst(client, 40, 600);
  int ok = 0, full = 0;
  for (auto id : ids) {
    auto reply = client.wait_reply(id, 60s);
    ASSERT_TRUE(reply) << "request " << id << " unanswered";
    if (reply->status == tp::Status::kOk) {
      ++ok;
    } else {
      EXPECT_EQ(reply->status, tp::Status::kUnavailable) << reply->error;
      EXPECT_NE(reply->error.find("queue full"), std::string::npos) << reply->error;
      EXPECT_NE(reply->error.find("at most 2"), std::string::npos) << reply->error;
      ++full;
    }
  }
  EXPECT_GE(ok, 1);
  EXPECT_GE(full, 1) << "40 requests at once never filled a queue of 2";
  auto s = client.wait_stats(
      "router",
      [&](const auto& m) { return m.count("refused_queue_full") && m.at("replies_ok") >= ok; },
      20s);
  ASSERT_TRUE(s) << "no router statistics";
  EXPECT_EQ((*s)["refused_queue_full"], full);
  EXPECT_EQ((*s)["replies_ok"], ok);
  EXPECT_FALSE(client.wait_reply(ids.back(), 500ms)) << "a request was answered twice";
}

TEST(graph, domains_are_isolated) {
  GraphPlace a{109, prefix("iso"), Vendor::kCycloneDds, Vendor::kCycloneDds};
  GraphPlace b{110, prefix("iso"), Vendor::kFastDds, Vendor::kFastDds};  // same topic names
  Graph ga(kBin, a, checkpoint_k4());
  Graph gb(kBin, b, checkpoint_k4());
  ga.start(4);
  gb.start_router();  // no actors on b
  GraphClient ca(Vendor::kCycloneDds, a.domain, a.prefix);
  GraphClient cb(Vendor::kFastDds, b.domain, b.prefix);
  ASSERT_TRUE(ca.wait_live(4, 60s));
  ASSERT_TRUE(cb.wait_router(30s));
  auto ra = ca.act(random_observation(1), {2, 22}, 1);
  auto rb = cb.act(random_observation(1), {2, 22}, 1);
  ASSERT_TRUE(ra);
  ASSERT_TRUE(rb);
  EXPECT_EQ(ra->status, tp::Status::kOk) << ra->error;
  EXPECT_FALSE(ra->degraded);
  // Graph b's router hears none of graph a's actors.
  EXPECT_EQ(rb->status, tp::Status::kUnavailable);
  EXPECT_NE(rb->error.find("no live component"), std::string::npos) << rb->error;
  // Statistics that count each router's one request (probes are bad requests, left out).
  auto counted = [](const auto& m) { return served(m) >= 1; };
  auto sa = ca.wait_stats("router", counted, 20s), sb = cb.wait_stats("router", counted, 20s);
  ASSERT_TRUE(sa);
  ASSERT_TRUE(sb);
  EXPECT_EQ(served(*sa), 1);
  EXPECT_EQ(served(*sb), 1);
  EXPECT_EQ((*sb)["live_components"], 0);
}

TEST(graph, terminated_actor_drains_without_failing_requests) {
  GraphPlace place{111, prefix("drain"), Vendor::kCycloneDds, Vendor::kCycloneDds};
  Graph g(kBin, place, checkpoint_k4());
  g.start(4, {"--step-deadline-ms", "2000"});
  GraphClient client(Vendor::kCycloneDds, place.domain, place.prefix);
  ASSERT_TRUE(client.wait_live(4, 60s));
  RequestStream stream(client);
  ASSERT_TRUE(stream.wait_for([](const Records& rs) { return rs.size() >= 3; }, 60s))
      << "3 replies before the drain";
  g.kill_actor(1, SIGTERM);  // waits for its exit
  ASSERT_TRUE(client.wait_live(3, 10s));
  const auto drained = Clock::now();
  ASSERT_TRUE(stream.wait_for(
      [&](const Records& rs) {
        return count_of(rs, [&](const auto& r) { return r.sent > drained; }) >= 3;
      },
      60s))
      << "3 replies to requests sent after the drain";
  stream.finish();
  const auto records = stream.snapshot();
  for (const auto& r : records) EXPECT_TRUE(r.ok) << r.error;
  // Statistics covering every request of the stream.
  auto s = client.wait_stats(
      "router", [&](const auto& m) { return served(m) >= double(records.size()); }, 20s);
  ASSERT_TRUE(s);
  ASSERT_GE(served(*s), double(records.size()));
  // Draining announced itself: the router never had to wait out a deadline.
  EXPECT_EQ((*s)["missed_deadlines"], 0);
  EXPECT_EQ((*s)["failed"], 0);
}

}  // namespace
}  // namespace fdp::testing
