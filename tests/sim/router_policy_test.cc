// The router client (sim_worker/remote) against a scripted responder that runs in this test
// process on a real DDS participant: the request it writes, the rows it executes, replies it
// must ignore or refuse, retries, and the missing router. The last test runs `fdp_sim eval
// --policy router` as a child process against the responder.
// Domains used here: 208, 224-232, one per test (other domains belong to other tests).
// Never two Fast DDS participants in this process at once: Fast DDS 2.9.1 deadlocks here when
// one of them deletes a reader while the other's liveliness (WLP) timer delivers intraprocess
// (seen as a hang in ~DataReaderImpl / ResourceEvent::unregister_timer; cf. eProsima/Fast-DDS
// #6193). So every in-process pair is Fast<->Cyclone or Cyclone<->Cyclone; Fast<->Fast runs
// across processes (the fdp_sim test). fdp_sim itself has one participant.
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <atomic>
#include <cmath>
#include <cstdio>
#include <map>
#include <mutex>
#include <regex>
#include <set>
#include <thread>

#include "common/error.h"
#include "sim_worker/remote/router_policy.h"
#include "sim_worker/suite.h"
#include "sim_worker/task.h"
#include "transport/participant.h"

#ifndef FDP_SIM_EXE
#error "FDP_SIM_EXE must name the fdp_sim executable"
#endif

namespace fdp::sim::remote {
namespace {

namespace tp = fdp::transport;
using namespace std::chrono_literals;
using ::testing::HasSubstr;
using tp::Vendor;

// Answers ActionRequests from the DDS callback with whatever `script` writes.
class Responder {
 public:
  using Script = std::function<void(const tp::ActionRequest&, tp::Writer<tp::ActionReply>&)>;
  Responder(Vendor vendor, int domain, Script script) : script_(std::move(script)) {
    tp::ParticipantOptions o;
    o.name = "scripted-router";
    participant_ = tp::make_participant(vendor, domain, o);
    replies_ = participant_->create_writer<tp::ActionReply>();
    tp::ReaderCallbacks<tp::EpisodeResult> rcb;
    rcb.on_data = [this](const tp::EpisodeResult& r, const tp::SampleInfo& i) {
      if (!i.valid_data) return;
      std::lock_guard<std::mutex> lock(mu_);
      results_.push_back(r);
    };
    results_reader_ = participant_->create_reader<tp::EpisodeResult>(rcb);
    tp::ReaderCallbacks<tp::ActionRequest> cb;
    cb.on_data = [this](const tp::ActionRequest& r, const tp::SampleInfo& i) {
      if (!i.valid_data) return;
      {
        std::lock_guard<std::mutex> lock(mu_);
        requests_.push_back(r);
      }
      // A volatile reply is lost if this writer has not yet discovered the client's reader
      // (the client's own match says nothing about ours); a client would recover by retrying.
      replies_.wait_for_matched(1, 3000ms);
      script_(r, replies_);
    };
    requests_reader_ = participant_->create_reader<tp::ActionRequest>(cb);
  }
  ~Responder() {
    requests_reader_ = {};
    results_reader_ = {};
  }
  // Until this responder's reply writer has discovered a client's reply reader (before that a
  // reply is lost). The tests wait for it so that a slow discovery never looks like a retry.
  bool wait_for_client(std::chrono::milliseconds timeout) const {
    return replies_.wait_for_matched(1, timeout);
  }
  std::vector<tp::ActionRequest> requests() const {
    std::lock_guard<std::mutex> lock(mu_);
    return requests_;
  }
  std::vector<tp::EpisodeResult> results() const {
    std::lock_guard<std::mutex> lock(mu_);
    return results_;
  }

 private:
  Script script_;
  std::shared_ptr<tp::Participant> participant_;
  tp::Writer<tp::ActionReply> replies_;
  tp::Reader<tp::EpisodeResult> results_reader_;
  tp::Reader<tp::ActionRequest> requests_reader_;
  mutable std::mutex mu_;
  std::vector<tp::ActionRequest> requests_;
  std::vector<tp::EpisodeResult> results_;
};

std::shared_ptr<RouterLink> client_link(Vendor vendor, int domain) {
  tp::ParticipantOptions o;
  o.name = "router-client-test";
  return std::make_shared<RouterLink>(tp::make_participant(vendor, domain, o),
                                      "test-" + std::to_string(domain));
}

// A chunk [horizon, kActionDim] whose value names (request, row, column).
tp::ActionReply chunk_reply(const tp::ActionRequest& r, uint32_t horizon, uint32_t from,
                            uint32_t count) {
  tp::ActionReply a;
  a.client_id = r.client_id;
  a.request_id = r.request_id;
  a.action_dims = {horizon, static_cast<uint32_t>(kActionDim)};
  for (uint32_t i = 0; i < horizon; ++i)
    for (int k = 0; k < kActionDim; ++k)
      a.actions.push_back(static_cast<float>(r.request_id * 1000 + i * 10 + k));
  a.execute_from = from;
  a.execute_count = count;
  a.weights = {0.25f, 0.75f};
  a.components_used = {0, 1};
  a.parameter_versions = {1, 1};
  return a;
}

struct History {
  explicit History(int task_id, int n = 2) : obs(n) {
    for (int t = 0; t < n; ++t) {
      obs[t].task_id = task_id;
      obs[t].step = t;
      for (int k = 0; k < kObsDim; ++k) obs[t].low_dim[k] = 0.5 * t + 0.01 * k;
    }
    for (auto& o : obs) ptrs.push_back(&o);
  }
  std::vector<Observation> obs;
  std::vector<const Observation*> ptrs;
};

RouterPolicyOptions fast_options() {
  RouterPolicyOptions o;
  o.request_timeout = 2000ms;
  o.retries = 0;
  o.wait_router = 5000ms;
  return o;
}

const Task& button_press() {
  static auto task = load_task("button-press");
  return *task;
}

void connect(const Responder& responder, RouterLink& link) {
  link.wait_for_router(10000ms);
  ASSERT_TRUE(responder.wait_for_client(10000ms)) << "responder's reply writer did not match";
}

template <typename F>
std::string error_of(F&& f) {
  try {
    f();
  } catch (const fdp::Error& e) {
    return e.what();
  }
  return "(no error)";
}

Vendor other(Vendor v) { return v == Vendor::kFastDds ? Vendor::kCycloneDds : Vendor::kFastDds; }

struct VendorCase {
  Vendor vendor;  // the client's; the responder runs on the other vendor
  int domain;
};

void PrintTo(const VendorCase& c, std::ostream* os) {
  *os << "client " << tp::to_string(c.vendor) << " on domain " << c.domain;
}

std::string vendor_name(const ::testing::TestParamInfo<VendorCase>& info) {
  return tp::to_string(info.param.vendor);
}

class RouterPolicyVendors : public ::testing::TestWithParam<VendorCase> {};

TEST_P(RouterPolicyVendors, ExecutesTheRowsTheReplyNames) {
  const auto [vendor, domain] = GetParam();
  Responder responder(other(vendor), domain, [](const tp::ActionRequest& r, auto& w) {
    auto a = chunk_reply(r, 16, 1, 8);
    a.degraded = r.request_id % 2 == 0;
    w.write(a);
  });
  auto link = client_link(vendor, domain);
  connect(responder, *link);
  RouterPolicyOptions o = fast_options();
  o.top_k = 3;
  o.deadline_us = 40000;
  RouterPolicy policy(link, o);
  EXPECT_EQ(policy.client_id(), "test-" + std::to_string(domain) + "-0");
  policy.reset(button_press(), 42);
  History h(button_press().task_id());
  const int64_t before = std::chrono::duration_cast<std::chrono::nanoseconds>(
                             std::chrono::system_clock::now().time_since_epoch())
                             .count();
  for (uint64_t call = 1; call <= 2; ++call) {
    auto rows = policy.act(h.ptrs);
    ASSERT_EQ(rows.size(), 8u);
    for (int i = 0; i < 8; ++i)
      for (int k = 0; k < kActionDim; ++k)
        EXPECT_EQ(rows[i][k], call * 1000 + (i + 1) * 10 + k) << "row " << i << " col " << k;
  }
  const auto reqs = responder.requests();
  ASSERT_EQ(reqs.size(), 2u);
  for (size_t i = 0; i < reqs.size(); ++i) {
    const auto& r = reqs[i];
    EXPECT_EQ(r.client_id, policy.client_id());
    EXPECT_EQ(r.request_id, i + 1);
    EXPECT_EQ(r.task_id, static_cast<uint32_t>(button_press().task_id()));
    EXPECT_EQ(r.observation_dims, (std::vector<uint32_t>{2, kObsDim}));
    ASSERT_EQ(r.observation.size(), 2u * kObsDim);
    for (int t = 0; t < 2; ++t)
      for (int k = 0; k < kObsDim; ++k)
        EXPECT_FLOAT_EQ(r.observation[t * kObsDim + k], static_cast<float>(0.5 * t + 0.01 * k));
    EXPECT_TRUE(r.image.empty());
    EXPECT_TRUE(r.image_dims.empty());
    EXPECT_EQ(r.seed, RouterPolicy::request_seed(42, i));
    EXPECT_EQ(r.top_k, 3u);
    EXPECT_EQ(r.deadline_us, 40000u);
    EXPECT_GE(r.sent_time_ns, before);
  }
  EXPECT_NE(reqs[0].seed, reqs[1].seed);
  EXPECT_EQ(policy.stats().requests, 2u);
  EXPECT_EQ(policy.stats().sent, 2u);
  EXPECT_EQ(policy.stats().retries, 0u);
  EXPECT_EQ(policy.stats().degraded, 1u);  // request 2
  EXPECT_EQ(policy.stats().latency_us.size(), 2u);
  EXPECT_GT(policy.stats().latency_percentile(0.5), 0.0);

  // Same episode seed, same request seeds (a new episode restarts the count).
  policy.reset(button_press(), 42);
  policy.act(h.ptrs);
  EXPECT_EQ(responder.requests().back().seed, RouterPolicy::request_seed(42, 0));
  EXPECT_EQ(responder.requests().back().request_id, 3u);
  EXPECT_NE(RouterPolicy::request_seed(42, 0), RouterPolicy::request_seed(43, 0));
}

INSTANTIATE_TEST_SUITE_P(sim_router, RouterPolicyVendors,
                         ::testing::Values(VendorCase{Vendor::kFastDds, 224},
                                           VendorCase{Vendor::kCycloneDds, 225}),
                         vendor_name);

TEST(sim_router, IgnoresOtherClientsAndLateReplies) {
  // Client on Fast DDS, responder on Cyclone DDS. Before each real answer the responder writes
  // one for another client and one for this client's previous request; after it, a duplicate.
  const int domain = 226;
  Responder responder(Vendor::kCycloneDds, domain, [](const tp::ActionRequest& r, auto& w) {
    auto other = chunk_reply(r, 8, 0, 8);
    other.client_id = r.client_id + "-someone-else";
    std::fill(other.actions.begin(), other.actions.end(), -1.0f);
    w.write(other);
    auto late = chunk_reply(r, 8, 0, 8);
    late.request_id = r.request_id - 1;
    std::fill(late.actions.begin(), late.actions.end(), -2.0f);
    w.write(late);
    w.write(chunk_reply(r, 8, 0, 8));
    w.write(chunk_reply(r, 8, 0, 8));  // duplicate
  });
  auto link = client_link(Vendor::kFastDds, domain);
  connect(responder, *link);
  RouterPolicy policy(link, fast_options());
  policy.reset(button_press(), 7);
  History h(button_press().task_id());
  for (uint64_t call = 1; call <= 2; ++call) {
    auto rows = policy.act(h.ptrs);
    ASSERT_EQ(rows.size(), 8u);
    for (int i = 0; i < 8; ++i) EXPECT_EQ(rows[i][0], call * 1000 + i * 10) << "row " << i;
  }
  // act 1: the reply to request 0; act 2: the duplicate of 1 and the late reply to 1.
  EXPECT_EQ(policy.stats().stale, 3u);
  EXPECT_EQ(policy.stats().requests, 2u);
  EXPECT_TRUE(tp::detail::poll_until([&] { return link->foreign_replies() == 2; }, 20000ms))
      << link->foreign_replies();
}

// Acting ahead: begin_act sends and returns; finish_act(n) executes the reply's window moved
// by n rows (as long as the horizon allows); misuse and a window past the chunk are named.
TEST(sim_router, ActingAheadMovesTheExecutedWindowByTheStepsTaken) {
  const int domain = 231;
  Responder responder(Vendor::kCycloneDds, domain, [](const tp::ActionRequest& r, auto& w) {
    w.write(chunk_reply(r, 16, 1, 8));
  });
  auto link = client_link(Vendor::kCycloneDds, domain);
  connect(responder, *link);
  auto o = fast_options();
  o.act_ahead = 3;
  RouterPolicy policy(link, o);
  EXPECT_EQ(policy.act_ahead(), 3);
  policy.reset(button_press(), 7);
  History h(button_press().task_id());
  policy.begin_act(h.ptrs);
  auto rows = policy.finish_act(3);
  ASSERT_EQ(rows.size(), 8u);
  for (int i = 0; i < 8; ++i) EXPECT_EQ(rows[i][0], 1000 + (1 + 3 + i) * 10) << "row " << i;
  // Near the horizon the window keeps what is left of the chunk.
  policy.begin_act(h.ptrs);
  rows = policy.finish_act(9);
  ASSERT_EQ(rows.size(), 6u);
  EXPECT_EQ(rows[0][0], 2000 + 10 * 10);
  policy.begin_act(h.ptrs);
  EXPECT_THAT(error_of([&] { policy.finish_act(15); }),
              HasSubstr("acting 15 actions ahead leaves nothing of a chunk of 16 rows"));
  EXPECT_THAT(error_of([&] { policy.finish_act(0); }), HasSubstr("finish_act without begin_act"));
  policy.begin_act(h.ptrs);
  EXPECT_THAT(error_of([&] { policy.begin_act(h.ptrs); }),
              HasSubstr("a chunk was begun and not taken"));
  // A new episode forgets the chunk begun for the last one; its reply is ignored as stale.
  policy.reset(button_press(), 8);
  rows = policy.act(h.ptrs);
  EXPECT_EQ(rows[0][0], 5000 + 10);
  EXPECT_EQ(policy.stats().requests, 3u);  // 1, 2 and 5: 3 was refused, 4 forgotten
  EXPECT_EQ(responder.requests().back().seed, RouterPolicy::request_seed(8, 0));
}

TEST(sim_router, BadChunkIsAClearError) {
  const int domain = 227;
  // One malformed answer per request, in this order.
  Responder responder(Vendor::kCycloneDds, domain, [](const tp::ActionRequest& r, auto& w) {
    tp::ActionReply a;
    switch (r.request_id) {
      case 1:  // action_dim 3
        a = chunk_reply(r, 8, 0, 8);
        a.action_dims = {8, 3};
        a.actions.resize(24);
        break;
      case 2:  // rows past the end of the chunk
        a = chunk_reply(r, 8, 6, 4);
        break;
      case 3:  // nothing to execute
        a = chunk_reply(r, 8, 0, 0);
        break;
      case 4:  // fewer values than the shape says
        a = chunk_reply(r, 8, 0, 8);
        a.actions.resize(30);
        break;
      default:
        a = chunk_reply(r, 16, 0, 8);
        a.action_dims = {16};
    }
    w.write(a);
  });
  auto link = client_link(Vendor::kCycloneDds, domain);
  connect(responder, *link);
  RouterPolicy policy(link, fast_options());
  policy.reset(button_press(), 1);
  History h(button_press().task_id());
  const auto act = [&] { policy.act(h.ptrs); };
  std::string e = error_of(act);
  EXPECT_THAT(e, HasSubstr("domain 227"));
  EXPECT_THAT(e, HasSubstr("request 1 of client " + policy.client_id()));
  EXPECT_THAT(e, HasSubstr("action_dim 3 (action_dims [8, 3]), expected 4"));
  EXPECT_THAT(error_of(act), HasSubstr("rows [6, 10) to execute lie outside the chunk of 8 rows"));
  EXPECT_THAT(error_of(act), HasSubstr("execute_count 0 (execute_from 0), expected >= 1"));
  EXPECT_THAT(error_of(act), HasSubstr("30 action values for action_dims [8, 4]"));
  EXPECT_THAT(error_of(act), HasSubstr("action_dims [16] should be [horizon, 4]"));
  EXPECT_EQ(policy.stats().requests, 0u);
}

TEST(sim_router, StatusNotOkSurfacesTheErrorText) {
  const int domain = 228;
  Responder responder(Vendor::kFastDds, domain, [](const tp::ActionRequest& r, auto& w) {
    tp::ActionReply a;
    a.client_id = r.client_id;
    a.request_id = r.request_id;
    a.status = tp::Status::kInternal;
    a.error = "the denoising loop threw: out of memory";
    w.write(a);
  });
  auto link = client_link(Vendor::kCycloneDds, domain);
  connect(responder, *link);
  RouterPolicy policy(link, fast_options());
  policy.reset(button_press(), 1);
  History h(button_press().task_id());
  const std::string e = error_of([&] { policy.act(h.ptrs); });
  EXPECT_THAT(e, HasSubstr("status 5 (internal)"));
  EXPECT_THAT(e, HasSubstr("the denoising loop threw: out of memory"));
  EXPECT_THAT(e, HasSubstr("domain 228 (cyclonedds)"));
}

// A router that answers unavailable (restarting, no live component yet) is asked again with
// back-off, within the budget of (retries + 1) request timeouts; then the error names why.
TEST(sim_router, UnavailableIsRetriedWithinTheBudget) {
  const int domain = 208;
  std::atomic<int> seen{0};
  std::atomic<int> unavailable_for{2};
  Responder responder(Vendor::kCycloneDds, domain, [&](const tp::ActionRequest& r, auto& w) {
    if (seen++ < unavailable_for) {
      tp::ActionReply a;
      a.client_id = r.client_id;
      a.request_id = r.request_id;
      a.status = tp::Status::kUnavailable;
      a.error = "no live component: none of this router's 4 components is announced";
      w.write(a);
      return;
    }
    w.write(chunk_reply(r, 8, 0, 8));
  });
  auto link = client_link(Vendor::kCycloneDds, domain);
  connect(responder, *link);
  RouterPolicyOptions o = fast_options();
  o.request_timeout = 1000ms;
  o.retries = 1;
  RouterPolicy policy(link, o);
  policy.reset(button_press(), 5);
  History h(button_press().task_id());
  auto rows = policy.act(h.ptrs);
  ASSERT_EQ(rows.size(), 8u);
  EXPECT_EQ(policy.stats().requests, 1u);
  EXPECT_EQ(policy.stats().sent, 3u);
  EXPECT_EQ(policy.stats().retries, 2u);
  auto reqs = responder.requests();
  ASSERT_EQ(reqs.size(), 3u);
  EXPECT_EQ(reqs[0].seed, reqs[2].seed);  // the same question each time
  EXPECT_EQ(reqs[0].observation, reqs[2].observation);

  // Unavailable for good: an error within the budget (2 x 1000 ms), naming the router's reason.
  unavailable_for = 1000000;
  const auto t0 = std::chrono::steady_clock::now();
  const std::string e = error_of([&] { policy.act(h.ptrs); });
  const auto waited = std::chrono::steady_clock::now() - t0;
  EXPECT_THAT(e, HasSubstr("answered unavailable"));
  EXPECT_THAT(e, HasSubstr("none of this router's 4 components is announced"));
  EXPECT_LT(waited, 20000ms);  // only against hanging
}

TEST(sim_router, SilentOnceRetriesThenSucceeds) {
  const int domain = 229;
  std::atomic<int> seen{0};
  std::atomic<bool> mute{false};
  Responder responder(Vendor::kCycloneDds, domain, [&](const tp::ActionRequest& r, auto& w) {
    if (seen++ == 0 || mute) return;  // the first request gets no answer
    w.write(chunk_reply(r, 8, 0, 8));
  });
  auto link = client_link(Vendor::kFastDds, domain);
  connect(responder, *link);
  RouterPolicyOptions o = fast_options();
  // Long enough that a busy machine never makes the answered resend look like a second retry.
  o.request_timeout = 1000ms;
  o.retries = 2;
  RouterPolicy policy(link, o);
  policy.reset(button_press(), 5);
  History h(button_press().task_id());
  auto rows = policy.act(h.ptrs);
  ASSERT_EQ(rows.size(), 8u);
  EXPECT_EQ(rows[0][0], 2000.0);  // the answer to the resent request 2
  EXPECT_EQ(policy.stats().retries, 1u);
  EXPECT_EQ(policy.stats().sent, 2u);
  EXPECT_EQ(policy.stats().requests, 1u);
  auto reqs = responder.requests();
  ASSERT_EQ(reqs.size(), 2u);
  EXPECT_EQ(reqs[0].request_id, 1u);
  EXPECT_EQ(reqs[1].request_id, 2u);
  EXPECT_EQ(reqs[0].seed, reqs[1].seed);  // a resend is the same question
  EXPECT_EQ(reqs[0].observation, reqs[1].observation);

  // A router that stops answering: three attempts, then an error naming where and how long.
  mute = true;
  const auto t0 = std::chrono::steady_clock::now();
  const std::string e = error_of([&] { policy.act(h.ptrs); });
  const auto waited = std::chrono::steady_clock::now() - t0;
  EXPECT_THAT(e, HasSubstr("domain 229 (fastdds), topic fdp_action_request"));
  EXPECT_THAT(e, HasSubstr("no reply to client " + policy.client_id() + " for requests 3..5"));
  EXPECT_THAT(e, HasSubstr("3 attempts of 1000 ms each"));
  // At least the three configured attempts; an upper bound only against hanging (ten times the
  // configured 3 s), never a speed requirement.
  EXPECT_GE(waited, 3000ms);
  EXPECT_LT(waited, 30000ms);
  EXPECT_EQ(policy.stats().retries, 3u);
}

TEST(sim_router, NoRouterFailsWithinTheWait) {
  const int domain = 232;
  for (Vendor v : {Vendor::kFastDds, Vendor::kCycloneDds}) {
    SCOPED_TRACE(tp::to_string(v));
    auto link = client_link(v, domain);
    RouterPolicyOptions o = fast_options();
    o.wait_router = 500ms;
    RouterPolicy policy(link, o);
    policy.reset(button_press(), 0);
    History h(button_press().task_id());
    const auto t0 = std::chrono::steady_clock::now();
    const std::string e = error_of([&] { policy.act(h.ptrs); });
    const auto waited = std::chrono::steady_clock::now() - t0;
    EXPECT_THAT(e, HasSubstr("no router on domain 232 (" + std::string(tp::to_string(v)) + ")"));
    EXPECT_THAT(e, HasSubstr("within 500 ms"));
    // At least the configured wait; an upper bound only against hanging (ten times the wait).
    EXPECT_GE(waited, 500ms);
    EXPECT_LT(waited, 5000ms);
    EXPECT_EQ(policy.stats().sent, 0u);
  }
}

TEST(sim_router, FdpSimEvalAgainstAScriptedRouter) {
  // fdp_sim (Fast DDS, two evaluation threads) against a Fast DDS responder that answers
  // "hold the hand where it is, gripper open" for 8 of 16 rows.
  const int domain = 230;
  Responder responder(Vendor::kFastDds, domain, [](const tp::ActionRequest& r, auto& w) {
    tp::ActionReply a;
    a.client_id = r.client_id;
    a.request_id = r.request_id;
    a.action_dims = {16, static_cast<uint32_t>(kActionDim)};
    const size_t newest = (r.observation_dims[0] - 1) * r.observation_dims[1];
    for (int i = 0; i < 16; ++i)
      for (int k = 0; k < kActionDim; ++k)
        a.actions.push_back(k < 3 ? r.observation[newest + k] : -1.0f);
    a.execute_from = 0;
    a.execute_count = 8;
    a.degraded = r.request_id == 3;
    w.write(a);
  });
  const int episodes = 3;
  const std::string cmd = std::string("timeout 150 ") + FDP_SIM_EXE +
                          " --log-level info eval --task button-press --episodes " +
                          std::to_string(episodes) +
                          " --seed 11 --policy router --threads 2 --dds fastdds --domain " +
                          std::to_string(domain) + " --request-timeout-ms 5000 2>&1";
  std::FILE* pipe = ::popen(cmd.c_str(), "r");
  ASSERT_NE(pipe, nullptr) << cmd;
  std::string all;
  char buf[4096];
  while (size_t n = std::fread(buf, 1, sizeof(buf), pipe)) all.append(buf, n);
  const int status = ::pclose(pipe);
  ASSERT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << cmd << "\n" << all;

  const int per_episode = (button_press().max_steps() + 7) / 8;  // eval runs to max_steps
  const auto reqs = responder.requests();
  EXPECT_EQ(static_cast<int>(reqs.size()), episodes * per_episode);
  std::set<std::string> clients;
  for (const auto& r : reqs) clients.insert(r.client_id);
  EXPECT_GE(clients.size(), 1u);
  EXPECT_LE(clients.size(), 2u);  // one RouterPolicy per evaluation thread
  EXPECT_THAT(all, HasSubstr("button-press"));
  EXPECT_THAT(all, HasSubstr("success   0/3"));
  std::smatch m;
  ASSERT_TRUE(std::regex_search(all, m,
                                std::regex("router: ([0-9]+) requests \\(0 retries, ([0-9]+) "
                                           "degraded, 0 late/duplicate replies ignored\\), round "
                                           "trip p50 [0-9.]+ ms p90 [0-9.]+ ms")))
      << all;
  EXPECT_EQ(std::stoi(m[1]), episodes * per_episode);
  EXPECT_EQ(std::stoi(m[2]), static_cast<int>(clients.size()));  // request 3 of each client
  ASSERT_TRUE(std::regex_search(all, m, std::regex("VmHWM ([0-9]+) KiB"))) << all;
  const long hwm_kib = std::stol(m[1]);
  std::printf("fdp_sim eval --policy router: VmHWM %ld KiB (%.1f MiB)\n", hwm_kib,
              hwm_kib / 1024.0);
  RecordProperty("vmhwm_kib", static_cast<int>(hwm_kib));

  // One EpisodeResult per episode, from the client that ran it.
  ASSERT_TRUE(
      tp::detail::poll_until([&] { return responder.results().size() >= episodes; }, 20000ms))
      << "awaited every episode's result for 20 s";
  const auto results = responder.results();
  EXPECT_EQ(results.size(), static_cast<size_t>(episodes));
  std::set<uint64_t> seeds;
  for (const auto& r : results) {
    EXPECT_EQ(r.policy, "router");
    EXPECT_EQ(r.task_name, "button-press");
    EXPECT_EQ(r.steps, static_cast<uint32_t>(button_press().max_steps()));
    EXPECT_EQ(r.episode_index, r.seed - 11);
    EXPECT_TRUE(clients.count(r.worker_id)) << r.worker_id;
    EXPECT_FALSE(r.success);
    seeds.insert(r.seed);
  }
  EXPECT_EQ(seeds, (std::set<uint64_t>{11, 12, 13}));
}

}  // namespace
}  // namespace fdp::sim::remote
