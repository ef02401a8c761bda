// Parameter streaming into a running graph: the learner's publisher (in this process, on a real
// DDS participant) sends versions of components and of the router; actors and the router service
// swap them in between requests. Domains 113-117.
#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <condition_variable>
#include <filesystem>
#include <mutex>
#include <thread>

#include <sys/wait.h>

#include "actor/score_server.h"
#include "learner/parameter_publisher.h"
#include "learner/train_job.h"
#include "policy/checkpoint.h"
#include "policy/model.h"
#include "policy/policy.h"
#include "sim_worker/collect.h"
#include "sim_worker/suite.h"
#include "tests/graph/graph_harness.h"
#include "tests/graph/image_request.h"
#include "transport/parameter_stream.h"

namespace fdp::testing {
namespace {

using namespace std::chrono_literals;
using Clock = std::chrono::steady_clock;
const GraphBinaries kBin{FDP_ROUTER_BIN, FDP_ACTOR_BIN};

std::string temp_path(const std::string& what) {
  return (std::filesystem::temp_directory_path() /
          fmt::format("fdp_streaming_{}_{}.pb", getpid(), what))
      .string();
}

struct Checkpoints {
  std::string a = temp_path("a"), b = temp_path("b");
  Checkpoints() {
    write_test_checkpoint(a, 4, 1);
    write_test_checkpoint(b, 4, 2);  // same architecture, other weights
  }
  ~Checkpoints() {
    std::filesystem::remove(a);
    std::filesystem::remove(b);
  }
};

std::shared_ptr<tp::Participant> participant(int domain, const std::string& prefix) {
  tp::ParticipantOptions o;
  o.topic_prefix = prefix;
  return tp::make_participant(tp::Vendor::kCycloneDds, domain, o);
}

double max_diff(const std::vector<float>& got, const torch::Tensor& want) {
  auto w = want.contiguous();
  double worst = got.size() == size_t(w.numel()) ? 0 : 1e9;
  for (size_t i = 0; i < got.size() && i < size_t(w.numel()); ++i) {
    worst = std::max(worst, std::abs(double(got[i]) - double(w.data_ptr<float>()[i])));
  }
  return worst;
}

using Records = std::vector<RequestStream::Record>;

// Waits until the stream holds `n` replies to requests sent after `t`.
bool wait_replies_after(RequestStream& stream, Clock::time_point t, size_t n,
                        std::chrono::milliseconds timeout = 60s) {
  return stream.wait_for(
      [&](const Records& rs) {
        return size_t(std::count_if(rs.begin(), rs.end(),
                                    [&](const auto& r) { return r.sent > t; })) >= n;
      },
      timeout);
}

// Waits until `pred(stats of source)` holds.
bool wait_stats(GraphClient& c, const std::string& source,
                const std::function<bool(std::map<std::string, double>&)>& pred,
                std::chrono::milliseconds timeout) {
  const auto until = Clock::now() + timeout;
  while (Clock::now() < until) {
    if (auto s = c.stats(source); s && pred(*s)) return true;
    std::this_thread::sleep_for(50ms);
  }
  return false;
}

TEST(streaming, new_versions_are_picked_up_mid_stream) {
  Checkpoints ck;
  GraphPlace place{113, fmt::format("p{}_new_", getpid()), tp::Vendor::kCycloneDds,
                   tp::Vendor::kFastDds};
  Graph g(kBin, place, ck.a);
  g.start(4, {"--step-deadline-ms", "2000"});
  GraphClient client(tp::Vendor::kCycloneDds, place.domain, place.prefix);
  ASSERT_TRUE(client.wait_live(4, 60s));
  learner::ParameterPublisher publisher(participant(place.domain, place.prefix));
  ASSERT_TRUE(publisher.wait_for_subscribers(5, 20s));  // the router and four actors

  RequestStream stream(client);
  ASSERT_TRUE(wait_replies_after(stream, Clock::time_point{}, 3)) << "3 replies before the update";
  auto b = policy::Policy::load(ck.b);
  auto comp2 = b.inference_module("component.2");
  comp2.param_version = 1000;
  auto router = b.inference_module("router");
  router.param_version = 1000;
  publisher.send(comp2);
  publisher.send(router);
  ASSERT_TRUE(wait_stats(
      client, "actor2", [](auto& s) { return s["parameter_version"] == 1000; }, 10s));
  ASSERT_TRUE(wait_stats(
      client, "router", [](auto& s) { return s["router_version"] == 1000; }, 10s));
  const auto updated = Clock::now();
  ASSERT_TRUE(wait_replies_after(stream, updated, 3))
      << "3 replies to requests sent after both updates were reported";
  stream.finish();
  const auto records = stream.snapshot();
  ASSERT_GE(records.size(), 6u);
  for (const auto& r : records) {
    EXPECT_TRUE(r.ok) << r.error;
    EXPECT_FALSE(r.degraded) << r.error;
  }
  EXPECT_EQ(records.back().versions.at(2), 1000u);

  // The graph now answers like policy A with B's component 2 and router.
  auto reference = policy::Policy::load(ck.a);
  reference.inference_model().load_module("component.2", comp2.tensors, "test");
  reference.inference_model().load_module("router", router.tensors, "test");
  const auto obs = random_observation(77);
  auto reply = client.act(obs, {2, 22}, 5);
  ASSERT_TRUE(reply);
  ASSERT_EQ(reply->status, tp::Status::kOk) << reply->error;
  policy::Observation ob;
  ob.low_dim = torch::tensor(obs).reshape({1, 2, 22});
  EXPECT_LE(max_diff(reply->actions, reference.act(ob, 5).actions), 1e-5);
  EXPECT_LE(max_diff(reply->weights, reference.act(ob, 5).weights), 1e-6);
  // ...and no longer like A.
  EXPECT_GT(max_diff(reply->actions, policy::Policy::load(ck.a).act(ob, 5).actions), 1e-3);
}

// An image policy's CNN streams like any module: after the learner sends B's encoder (the
// CNN), router and component 1, the graph answers an image request as A with those modules.
TEST(streaming, an_image_policy_takes_a_streamed_cnn_encoder) {
  constexpr int64_t kSide = 12;
  const std::string a = temp_path("img_a"), b = temp_path("img_b");
  write_test_checkpoint(a, 2, 3, 32, kSide);
  write_test_checkpoint(b, 2, 4, 32, kSide);  // same architecture, other weights
  GraphPlace place{122, fmt::format("p{}_img_", getpid()), tp::Vendor::kCycloneDds,
                   tp::Vendor::kFastDds};
  Graph g(kBin, place, a);
  g.start(2, {"--step-deadline-ms", "5000"});
  GraphClient client(tp::Vendor::kCycloneDds, place.domain, place.prefix);
  ASSERT_TRUE(client.wait_live(2, 60s));
  learner::ParameterPublisher publisher(participant(place.domain, place.prefix));
  ASSERT_TRUE(publisher.wait_for_subscribers(3, 20s));  // the router and two actors
  auto pb = policy::Policy::load(b);
  std::vector<policy::checkpoint::Module> sent;
  for (const auto* name : {"encoder", "router", "component.1"}) {
    auto m = pb.inference_module(name);
    m.param_version = 1000;
    publisher.send(m);
    sent.push_back(std::move(m));
  }
  ASSERT_TRUE(wait_stats(
      client, "router", [](auto& s) { return s["encoder_version"] == 1000; }, 10s));
  ASSERT_TRUE(wait_stats(
      client, "router", [](auto& s) { return s["router_version"] == 1000; }, 10s));
  ASSERT_TRUE(wait_stats(
      client, "actor1", [](auto& s) { return s["parameter_version"] == 1000; }, 10s));

  auto reference = policy::Policy::load(a);
  for (const auto& m : sent) reference.inference_model().load_module(m.name, m.tensors, "test");
  const auto req = random_image_request(91, 7, kSide, 33);
  auto reply = client.wait_reply(client.send(req), 20s);
  ASSERT_TRUE(reply);
  ASSERT_EQ(reply->status, tp::Status::kOk) << reply->error;
  EXPECT_FALSE(reply->degraded) << reply->error;
  const auto ob = in_process_observation(req);
  EXPECT_LE(max_diff(reply->actions, reference.act(ob, req.seed).actions), 1e-5);
  EXPECT_GT(max_diff(reply->actions, policy::Policy::load(a).act(ob, req.seed).actions), 1e-3)
      << "the graph still answers as A";
  std::filesystem::remove(a);
  std::filesystem::remove(b);
}

// A real actor process, driven step by step by this test (playing a router): a version that
// arrives between two steps of a request serves the next request, never the rest of this one.
// The actor used to apply a version once it had been idle for 150 ms, so this test's pause
// (waiting for the actor to report the new version) made step 1 answer with the new weights, a
// version change a router refuses (it waited out the step deadline and answered degraded).
TEST(streaming, a_request_in_progress_finishes_on_the_version_it_began_with) {
  Checkpoints ck;
  GraphPlace place{119, fmt::format("p{}_pin_", getpid()), tp::Vendor::kCycloneDds,
                   tp::Vendor::kFastDds};
  Graph g(kBin, place, ck.a);
  g.start_actor(2);
  auto p = participant(place.domain, place.prefix);
  auto requests = p->create_writer<tp::ScoreRequest>();
  std::mutex mutex;
  std::condition_variable cv;
  std::vector<tp::ScoreReply> replies;
  tp::ReaderCallbacks<tp::ScoreReply> cb;
  cb.on_data = [&](const tp::ScoreReply& r, const tp::SampleInfo& info) {
    if (!info.valid_data) return;
    std::lock_guard<std::mutex> lock(mutex);
    replies.push_back(r);
    cv.notify_all();
  };
  auto reader = p->create_reader<tp::ScoreReply>(cb);
  ASSERT_TRUE(requests.wait_for_matched(1, 30s)) << "the actor's request reader never matched";
  GraphClient client(tp::Vendor::kCycloneDds, place.domain, place.prefix);
  learner::ParameterPublisher publisher(participant(place.domain, place.prefix));
  ASSERT_TRUE(publisher.wait_for_subscribers(1, 20s));

  const auto component = policy::load_component(ck.a, 2);
  auto make = [&](uint64_t id, uint32_t step) {
    torch::manual_seed(100 * id + step);
    auto x = torch::randn({2, component.shape.horizon, component.shape.action_dim});
    auto cond = torch::randn({2, component.shape.cond_dim});
    tp::ScoreRequest r;
    r.router_id = "test-router";
    r.request_id = id;
    r.step_index = step;
    r.timestep = 50 - step;
    r.noisy_actions.assign(x.data_ptr<float>(), x.data_ptr<float>() + x.numel());
    r.action_dims = {2, uint32_t(component.shape.horizon), uint32_t(component.shape.action_dim)};
    r.conditioning.assign(cond.data_ptr<float>(), cond.data_ptr<float>() + cond.numel());
    r.conditioning_dims = {2, uint32_t(component.shape.cond_dim)};
    return r;
  };
  // Sends (again, until answered: the actor's reply writer matches us asynchronously) and waits.
  auto ask = [&](const tp::ScoreRequest& r) -> std::optional<tp::ScoreReply> {
    const auto until = Clock::now() + 30s;
    while (Clock::now() < until) {
      requests.write(r);
      std::unique_lock<std::mutex> lock(mutex);
      const bool got = cv.wait_for(lock, 1s, [&] {
        return std::any_of(replies.begin(), replies.end(), [&](const auto& x) {
          return x.request_id == r.request_id && x.step_index == r.step_index;
        });
      });
      if (!got) continue;
      for (const auto& x : replies) {
        if (x.request_id == r.request_id && x.step_index == r.step_index) return x;
      }
    }
    return std::nullopt;
  };
  const uint64_t old_version = component.parameter_version;
  auto step0 = ask(make(1, 0));
  ASSERT_TRUE(step0) << "step 0 unanswered";
  ASSERT_EQ(step0->status, tp::Status::kOk) << step0->error;
  EXPECT_EQ(step0->parameter_version, old_version);

  auto comp2 = policy::Policy::load(ck.b).inference_module("component.2");
  comp2.param_version = 1000;
  publisher.send(comp2);
  ASSERT_TRUE(wait_stats(
      client, "actor2", [](auto& s) { return s["parameter_version"] == 1000; }, 20s))
      << "the actor never reported version 1000";

  const auto r1 = make(1, 1);
  auto step1 = ask(r1);
  ASSERT_TRUE(step1) << "step 1 unanswered";
  ASSERT_EQ(step1->status, tp::Status::kOk) << step1->error;
  EXPECT_EQ(step1->parameter_version, old_version) << "a request changed version mid-way";
  // What a ScoreServer holding only `component` answers to `r`, value by value.
  auto expect_answered_by = [](policy::SingleComponent component, const tp::ScoreRequest& r,
                               const tp::ScoreReply& got, const char* what) {
    auto want = actor::ScoreServer(std::move(component)).handle(r);
    ASSERT_TRUE(want);
    ASSERT_EQ(got.eps.size(), want->eps.size());
    for (size_t i = 0; i < got.eps.size(); ++i) {
      ASSERT_NEAR(got.eps[i], want->eps[i], 1e-5) << what << ": eps " << i;
    }
  };
  expect_answered_by(policy::load_component(ck.a, 2), r1, *step1, "step 1 is not A's");

  const auto r2 = make(2, 0);
  auto next = ask(r2);
  ASSERT_TRUE(next) << "the next request unanswered";
  EXPECT_EQ(next->parameter_version, 1000u);
  expect_answered_by(policy::load_component(ck.b, 2), r2, *next, "request 2 is not B's");
}

TEST(streaming, partial_and_corrupt_versions_are_discarded) {
  Checkpoints ck;
  GraphPlace place{114, fmt::format("p{}_bad_", getpid()), tp::Vendor::kCycloneDds,
                   tp::Vendor::kCycloneDds};
  Graph g(kBin, place, ck.a);
  g.start(4);
  GraphClient client(tp::Vendor::kCycloneDds, place.domain, place.prefix);
  ASSERT_TRUE(client.wait_live(4, 60s));
  auto p = participant(place.domain, place.prefix);
  auto writer = p->create_writer<tp::ParameterChunk>();
  ASSERT_TRUE(writer.wait_for_matched(5, 20s));

  auto b = policy::Policy::load(ck.b);
  auto m = b.inference_module("component.1");
  const auto bytes = policy::checkpoint::encode_module(m);
  // Corrupt: one byte flipped, the hash of the original.
  auto corrupt = tp::make_chunks("component.1", 1, 500, bytes, 20000);
  ASSERT_GE(corrupt.size(), 2u);
  corrupt[1].data[7] ^= 0x5a;
  for (auto& c : corrupt) writer.write(c);
  // Partial: every chunk but the last of a newer version.
  auto partial = tp::make_chunks("component.1", 1, 600, bytes, 20000);
  for (size_t i = 0; i + 1 < partial.size(); ++i) writer.write(partial[i]);
  ASSERT_TRUE(wait_stats(
      client, "actor1", [](auto& s) { return s["updates_rejected"] >= 1; }, 10s));
  auto s = client.stats("actor1");
  ASSERT_TRUE(s);
  EXPECT_EQ((*s)["updates_applied"], 0);
  const uint64_t original =
      policy::Policy::load(ck.a).inference_module("component.1").param_version;
  EXPECT_EQ((*s)["parameter_version"], double(original));
  // The old version keeps serving, exactly.
  const auto obs = random_observation(3);
  auto reply = client.act(obs, {2, 22}, 9);
  ASSERT_TRUE(reply);
  ASSERT_EQ(reply->status, tp::Status::kOk) << reply->error;
  EXPECT_EQ(reply->parameter_versions.at(1), original);
  policy::Observation ob;
  ob.low_dim = torch::tensor(obs).reshape({1, 2, 22});
  EXPECT_LE(max_diff(reply->actions, policy::Policy::load(ck.a).act(ob, 9).actions), 1e-5);
  // A complete, valid version afterwards is taken. The chunks arrive in order (reliable
  // topic), so by then every chunk of 500 and 600 has been handled: none of them was applied.
  for (auto& c : tp::make_chunks("component.1", 1, 700, bytes, 20000)) writer.write(c);
  ASSERT_TRUE(wait_stats(
      client, "actor1",
      [](auto& s) { return s["parameter_version"] == 700 && s["updates_applied"] >= 1; }, 10s));
  s = client.stats("actor1");
  ASSERT_TRUE(s);
  EXPECT_EQ((*s)["updates_applied"], 1) << "the corrupt or the partial version was applied";
}

TEST(streaming, frozen_actor_ignores_updates) {
  Checkpoints ck;
  GraphPlace place{115, fmt::format("p{}_frozen_", getpid()), tp::Vendor::kCycloneDds,
                   tp::Vendor::kCycloneDds};
  Graph g(kBin, place, ck.a);
  g.start(4);
  GraphClient client(tp::Vendor::kCycloneDds, place.domain, place.prefix);
  ASSERT_TRUE(client.wait_live(4, 60s));
  auto p = participant(place.domain, place.prefix);
  auto control = p->create_writer<tp::ControlCommand>();
  std::mutex mutex;
  std::map<uint32_t, bool> frozen;
  tp::ReaderCallbacks<tp::ComponentAnnouncement> acb;
  acb.on_data = [&](const tp::ComponentAnnouncement& a, const tp::SampleInfo& info) {
    if (!info.valid_data) return;
    std::lock_guard<std::mutex> lock(mutex);
    frozen[a.component_index] = a.frozen;
  };
  auto announcements = p->create_reader<tp::ComponentAnnouncement>(acb);
  ASSERT_TRUE(control.wait_for_matched(4, 20s));
  learner::ParameterPublisher publisher(p);
  ASSERT_TRUE(publisher.wait_for_subscribers(5, 20s));

  // A freeze and a shutdown that name no component or actor are refused by every actor.
  for (auto command : {tp::Command::kFreeze, tp::Command::kShutdown}) {
    tp::ControlCommand wildcard;
    wildcard.command_id = 100 + static_cast<int>(command);
    wildcard.sender_id = "test";
    wildcard.command = command;
    wildcard.component_index = -1;
    control.write(wildcard);
  }
  for (int c = 0; c < 4; ++c) {
    const std::string source = "actor" + std::to_string(c);
    ASSERT_TRUE(wait_stats(
        client, source, [](auto& s) { return s["control_refused"] >= 2; }, 10s))
        << source << " did not refuse the wildcard commands";
    EXPECT_EQ((*client.stats(source))["frozen"], 0) << source;
  }
  ASSERT_TRUE(client.wait_live(4, 5s)) << "a wildcard shutdown stopped an actor";

  tp::ControlCommand freeze;
  freeze.command_id = 1;
  freeze.sender_id = "test";
  freeze.command = tp::Command::kFreeze;
  freeze.component_index = 0;
  control.write(freeze);
  const auto until = Clock::now() + 10s;
  bool seen = false;
  while (!seen && Clock::now() < until) {
    std::this_thread::sleep_for(50ms);
    std::lock_guard<std::mutex> lock(mutex);
    seen = frozen.count(0) && frozen[0];
  }
  ASSERT_TRUE(seen) << "actor 0 never announced itself frozen";

  auto b = policy::Policy::load(ck.b);
  for (int c : {0, 3}) {
    auto m = b.inference_module(policy::component_module(c));
    m.param_version = 2000;
    publisher.send(m);
  }
  // Component 3 takes its update; frozen component 0 ignores its one.
  ASSERT_TRUE(wait_stats(
      client, "actor3", [](auto& s) { return s["parameter_version"] == 2000; }, 10s));
  ASSERT_TRUE(wait_stats(
      client, "actor0", [](auto& s) { return s["updates_ignored_frozen"] >= 1; }, 10s));
  auto s0 = client.stats("actor0");
  EXPECT_NE((*s0)["parameter_version"], 2000);
  EXPECT_EQ((*s0)["updates_applied"], 0);
  EXPECT_EQ((*s0)["frozen"], 1);

  // Unfrozen again, it takes the next version.
  auto unfreeze = freeze;
  unfreeze.command_id = 2;
  unfreeze.command = tp::Command::kUnfreeze;
  control.write(unfreeze);
  const auto until_unfrozen = Clock::now() + 10s;
  bool unfrozen = false;
  while (!unfrozen && Clock::now() < until_unfrozen) {
    std::this_thread::sleep_for(20ms);
    std::lock_guard<std::mutex> lock(mutex);
    unfrozen = frozen.count(0) && !frozen[0];
  }
  ASSERT_TRUE(unfrozen) << "actor 0 never announced itself unfrozen (awaited 10 s)";
  auto m0 = b.inference_module("component.0");
  m0.param_version = 2100;
  publisher.send(m0);
  EXPECT_TRUE(wait_stats(
      client, "actor0", [](auto& s) { return s["parameter_version"] == 2100; }, 10s));
}

}  // namespace
}  // namespace fdp::testing

namespace fdp::testing {
namespace {

// A small trained base policy (FDP K = 4, CI config) on reach demonstrations, and a dataset
// of a second task, in a temporary directory.
struct LearnerFixture {
  std::filesystem::path dir;
  std::string reach, door, config, base;
  explicit LearnerFixture(const std::string& name) {
    dir = std::filesystem::temp_directory_path() / fmt::format("fdp_{}_{}", name, getpid());
    std::filesystem::create_directories(dir);
    reach = (dir / "reach.hdf5").string();
    door = (dir / "door.hdf5").string();
    sim::CollectOptions co;
    co.episodes = 6;
    co.seed = 2;
    co.threads = 1;
    sim::collect(sim::load_task("reach"), reach, co);
    co.seed = 3;
    sim::collect(sim::load_task("door-open"), door, co);
    config = std::string(FDP_SOURCE_DIR) + "/learner/configs/fdp_k4_ci.pbtxt";
    base = (dir / "fdp.pb").string();
    learner::TrainOptions t;
    t.data = {reach};
    t.config = config;
    t.out = base;
    t.steps = 20;
    t.val_every = 1000;
    learner::run_training(t);
  }
  ~LearnerFixture() { std::filesystem::remove_all(dir); }
};

std::vector<std::string> publish_args(const GraphPlace& place, int every) {
  return {"--publish",  "--publish-every", std::to_string(every),        "--dds",
          "cyclonedds", "--domain",        std::to_string(place.domain), "--topic-prefix",
          place.prefix};
}

std::vector<std::string> concat(std::vector<std::string> a, const std::vector<std::string>& b) {
  a.insert(a.end(), b.begin(), b.end());
  return a;
}

// The graph answers `obs` like `checkpoint` in process does (the client sends task 0).
void expect_answers_like(GraphClient& client, const std::string& checkpoint) {
  const auto obs = random_observation(5);
  auto reply = client.act(obs, {2, 22}, 3);
  ASSERT_TRUE(reply);
  ASSERT_EQ(reply->status, tp::Status::kOk) << reply->error;
  policy::Observation ob;
  ob.low_dim = torch::tensor(obs).reshape({1, 2, 22});
  ob.task_id = torch::zeros({1}, torch::kInt64);
  EXPECT_LE(max_diff(reply->actions, policy::Policy::load(checkpoint).act(ob, 3).actions), 1e-5);
}

// fdp_learner train --publish against a running graph: the actors and the router follow the
// training run, no request fails, and the graph ends up answering like the final checkpoint.
TEST(streaming, learner_publishes_to_a_running_graph) {
  LearnerFixture f("streaming_learner");
  const std::string ckpt = f.base;
  GraphPlace place{116, fmt::format("p{}_learner_", getpid()), tp::Vendor::kCycloneDds,
                   tp::Vendor::kCycloneDds};
  Graph g(kBin, place, ckpt);
  g.start(4, {"--step-deadline-ms", "2000"});
  GraphClient client(tp::Vendor::kCycloneDds, place.domain, place.prefix);
  ASSERT_TRUE(client.wait_live(4, 60s));
  RequestStream stream(client);

  ChildProcess learner_run(
      concat({FDP_LEARNER_BIN, "train", "--data", f.reach, "--config", f.config, "--out", ckpt,
              "--resume", "--steps", "80", "--val-every", "1000"},
             publish_args(place, 20)));
  auto status = learner_run.wait(180s);
  ASSERT_TRUE(status && WIFEXITED(*status) && WEXITSTATUS(*status) == 0) << "fdp_learner failed";
  const auto final_version =
      policy::checkpoint::read(ckpt, {"component.0"}).at("component.0").param_version;
  ASSERT_GT(final_version, 20u);
  for (int i = 0; i < 4; ++i) {
    EXPECT_TRUE(wait_stats(
        client, "actor" + std::to_string(i),
        [&](auto& s) { return s["parameter_version"] == double(final_version); }, 10s))
        << "actor " << i << " did not reach version " << final_version;
  }
  EXPECT_TRUE(wait_stats(
      client, "router", [&](auto& s) { return s["router_version"] == double(final_version); },
      10s));
  EXPECT_TRUE(wait_replies_after(stream, Clock::now(), 3))
      << "3 replies to requests sent after the final versions were reported";
  stream.finish();
  const auto records = stream.snapshot();
  ASSERT_GE(records.size(), 3u);
  for (const auto& r : records) {
    EXPECT_TRUE(r.ok) << r.error;
    EXPECT_FALSE(r.degraded) << r.error;
  }
  // The graph now answers like the checkpoint the learner wrote at its last step.
  auto reply = client.act(random_observation(5), {2, 22}, 3);
  ASSERT_TRUE(reply);
  EXPECT_EQ(reply->parameter_versions, std::vector<uint64_t>(4, final_version));
  expect_answers_like(client, ckpt);
}

// fdp_learner adapt --mode new-component against a running graph: a fifth actor started with
// --await-parameters gets its weights from the learner, and the router switches to the grown
// router only once that actor serves the matching version. Every request is answered without
// degradation, before, during and after the switch.
TEST(streaming, new_component_joins_a_running_graph) {
  LearnerFixture f("streaming_grow");
  GraphPlace place{117, fmt::format("p{}_grow_", getpid()), tp::Vendor::kCycloneDds,
                   tp::Vendor::kCycloneDds};
  Graph g(kBin, place, f.base);
  g.start(4, {"--step-deadline-ms", "2000"});
  GraphClient client(tp::Vendor::kCycloneDds, place.domain, place.prefix);
  ASSERT_TRUE(client.wait_live(4, 60s));
  RequestStream stream(client);
  g.start_actor(4, {"--await-parameters", "--source", "1"});
  // The fifth actor is up (its statistics reach us) before the learner that feeds it starts: on a
  // busy machine its start-up could outlast the short adaptation run and miss every version.
  ASSERT_TRUE(wait_stats(
      client, "actor4", [](auto&) { return true; }, 60s))
      << "actor 4 never published statistics (awaited 60 s)";

  const std::string adapted = (f.dir / "adapted.pb").string();
  ChildProcess learner_run(
      concat({FDP_LEARNER_BIN, "adapt", "--from", f.base, "--mode", "new-component", "--data",
              f.door, "--out", adapted, "--steps", "60"},
             publish_args(place, 20)));
  auto status = learner_run.wait(180s);
  ASSERT_TRUE(status && WIFEXITED(*status) && WEXITSTATUS(*status) == 0) << "fdp_learner failed";
  const auto modules = policy::checkpoint::read(adapted, {"component.0", "component.4", "router"});
  const auto version = modules.at("component.4").param_version;
  ASSERT_EQ(modules.at("router").param_version, version);
  EXPECT_TRUE(wait_stats(
      client, "actor4", [&](auto& s) { return s["parameter_version"] == double(version); }, 10s));
  EXPECT_TRUE(wait_stats(
      client, "router",
      [&](auto& s) {
        return s["num_components"] == 5 && s["live_components"] == 5 &&
               s["router_version"] == double(version);
      },
      10s));
  EXPECT_TRUE(wait_replies_after(stream, Clock::now(), 3))
      << "3 replies to requests sent after the router reported the grown policy";
  stream.finish();
  size_t with_five = 0;
  const auto records = stream.snapshot();
  for (const auto& r : records) {
    EXPECT_TRUE(r.ok) << r.error;
    EXPECT_FALSE(r.degraded) << r.error;
    if (r.ok && r.used == 5) ++with_five;
  }
  EXPECT_GT(with_five, 0u) << "no streamed request used the new component (" << records.size()
                           << " requests)";
  // Old components are frozen (their base versions); the new one has the learner's last.
  auto reply = client.act(random_observation(5), {2, 22}, 3);
  ASSERT_TRUE(reply);
  const auto old = modules.at("component.0").param_version;
  EXPECT_EQ(reply->parameter_versions, (std::vector<uint64_t>{old, old, old, old, version}));
  expect_answers_like(client, adapted);
}

}  // namespace
}  // namespace fdp::testing
