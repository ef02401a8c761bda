// ScoreServer: one component's answers to score requests, and which parameter version answers
// them when a new one is swapped in while requests are in progress.
#include "actor/score_server.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>

#include "policy/single_component.h"
#include "tests/graph/graph_harness.h"

namespace fdp::actor {
namespace {

namespace tp = fdp::transport;

struct Checkpoints {
  std::string a, b;
  Checkpoints() {
    const auto dir = std::filesystem::temp_directory_path();
    a = (dir / fmt::format("fdp_score_server_{}_a.pb", getpid())).string();
    b = (dir / fmt::format("fdp_score_server_{}_b.pb", getpid())).string();
    testing::write_test_checkpoint(a, 4, 1);
    testing::write_test_checkpoint(b, 4, 2);  // same architecture, other weights
  }
  ~Checkpoints() {
    std::filesystem::remove(a);
    std::filesystem::remove(b);
  }
};

const Checkpoints& checkpoints() {
  static Checkpoints c;
  return c;
}

// Step `step` of `router`'s request `id` for component 2, with inputs fixed by `seed`.
tp::ScoreRequest request(const policy::SingleComponent& c, const std::string& router, uint64_t id,
                         uint32_t step, uint64_t seed) {
  torch::manual_seed(seed);
  const int64_t batch = 3;
  auto x = torch::randn({batch, c.shape.horizon, c.shape.action_dim});
  auto cond = torch::randn({batch, c.shape.cond_dim});
  tp::ScoreRequest r;
  r.router_id = router;
  r.request_id = id;
  r.step_index = step;
  r.timestep = static_cast<uint32_t>(c.train_steps - 1 - step);
  r.noisy_actions.assign(x.data_ptr<float>(), x.data_ptr<float>() + x.numel());
  r.action_dims = {uint32_t(batch), uint32_t(c.shape.horizon), uint32_t(c.shape.action_dim)};
  r.conditioning.assign(cond.data_ptr<float>(), cond.data_ptr<float>() + cond.numel());
  r.conditioning_dims = {uint32_t(batch), uint32_t(c.shape.cond_dim)};
  return r;
}

// The eps a server holding only `checkpoint`'s component 2 answers.
std::vector<float> eps_of(const std::string& checkpoint, const tp::ScoreRequest& r) {
  ScoreServer server(policy::load_component(checkpoint, 2));
  auto reply = server.handle(r);
  EXPECT_TRUE(reply && reply->status == tp::Status::kOk) << (reply ? reply->error : "no reply");
  return reply ? reply->eps : std::vector<float>{};
}

// A version swapped in between two steps of a request must not answer that request's later
// steps: a router drops a batch's replies when their version changes (the actor used to apply
// streamed versions whenever it had been idle for 150 ms, which a busy router's step gap
// exceeds). The next request gets the new version.
TEST(score_server, a_request_in_progress_finishes_on_the_version_it_began_with) {
  const auto& ck = checkpoints();
  ScoreServer server(policy::load_component(ck.a, 2));
  const auto& c = server.component();
  const uint64_t old_version = c.parameter_version;
  auto first = server.handle(request(c, "router-a", 1, 0, 11));
  ASSERT_TRUE(first && first->status == tp::Status::kOk) << first->error;
  EXPECT_EQ(first->parameter_version, old_version);

  auto b = policy::load_component(ck.b, 2);
  server.replace(b.stack, 1000);
  EXPECT_EQ(server.parameter_version(), 1000u);

  const auto step1 = request(c, "router-a", 1, 1, 12);
  auto later = server.handle(step1);
  ASSERT_TRUE(later && later->status == tp::Status::kOk) << later->error;
  EXPECT_EQ(later->parameter_version, old_version);
  EXPECT_EQ(later->eps, eps_of(ck.a, step1)) << "step 1 answered with other weights than A's";

  const auto next = request(c, "router-a", 2, 0, 13);
  auto fresh = server.handle(next);
  ASSERT_TRUE(fresh && fresh->status == tp::Status::kOk) << fresh->error;
  EXPECT_EQ(fresh->parameter_version, 1000u);
  EXPECT_EQ(fresh->eps, eps_of(ck.b, next)) << "the next request is not answered with B's weights";
  EXPECT_NE(eps_of(ck.a, next), eps_of(ck.b, next));  // the two checkpoints differ at all
}

// Routers are pinned one by one: a router that begins after the swap gets the new version while
// another router's request in progress keeps the old one.
TEST(score_server, routers_are_pinned_separately) {
  const auto& ck = checkpoints();
  ScoreServer server(policy::load_component(ck.a, 2));
  const auto& c = server.component();
  const uint64_t old_version = c.parameter_version;
  ASSERT_EQ(server.handle(request(c, "router-a", 7, 0, 1))->parameter_version, old_version);
  server.replace(policy::load_component(ck.b, 2).stack, 1000);
  // Same request id from another router: a different request.
  EXPECT_EQ(server.handle(request(c, "router-b", 7, 0, 2))->parameter_version, 1000u);
  EXPECT_EQ(server.handle(request(c, "router-a", 7, 1, 3))->parameter_version, old_version);
  EXPECT_EQ(server.handle(request(c, "router-b", 7, 1, 4))->parameter_version, 1000u);
  EXPECT_EQ(server.pinned_requests(), 2u);
}

// Router ids come from the network: pins are bounded, the least recently used one goes first
// (its router's later steps then get the current version, which that router refuses cleanly).
TEST(score_server, pins_are_bounded_least_recently_used_first) {
  const auto& ck = checkpoints();
  ScoreServer server(policy::load_component(ck.a, 2));
  const auto& c = server.component();
  const uint64_t old_version = c.parameter_version;
  const size_t n = ScoreServer::kMaxPins + 10;
  for (size_t i = 0; i < n; ++i) {
    auto r = request(c, fmt::format("router-{}", i), 1, 0, 5);
    ASSERT_TRUE(server.handle(r));
  }
  EXPECT_EQ(server.pinned_requests(), ScoreServer::kMaxPins);
  server.replace(policy::load_component(ck.b, 2).stack, 1000);
  // The newest routers kept their pins; the oldest were released.
  EXPECT_EQ(server.handle(request(c, fmt::format("router-{}", n - 1), 1, 1, 6))->parameter_version,
            old_version);
  EXPECT_EQ(server.handle(request(c, "router-0", 1, 1, 6))->parameter_version, 1000u);
  EXPECT_EQ(server.pinned_requests(), ScoreServer::kMaxPins);
}

// A malformed request pins nothing (it is answered kBadRequest before any pin is made).
TEST(score_server, malformed_requests_pin_nothing) {
  const auto& ck = checkpoints();
  ScoreServer server(policy::load_component(ck.a, 2));
  auto r = request(server.component(), "router-bad", 1, 0, 8);
  r.noisy_actions.pop_back();
  auto reply = server.handle(r);
  ASSERT_TRUE(reply);
  EXPECT_EQ(reply->status, tp::Status::kBadRequest);
  EXPECT_NE(reply->error.find("noisy_actions has"), std::string::npos) << reply->error;
  EXPECT_EQ(server.pinned_requests(), 0u);
}

// A router id longer than transport::kMaxIdBytes is refused by name and pins nothing: a peer
// could otherwise make the actor keep kMaxPins copies of megabyte-long ids.
TEST(score_server, an_oversized_router_id_is_refused_by_name) {
  const auto& ck = checkpoints();
  ScoreServer server(policy::load_component(ck.a, 2));
  const std::string id(tp::kMaxIdBytes + 1, 'r');
  auto reply = server.handle(request(server.component(), id, 1, 0, 8));
  ASSERT_TRUE(reply);
  EXPECT_EQ(reply->status, tp::Status::kBadRequest);
  EXPECT_NE(reply->error.find("router_id has 257 bytes, at most 256"), std::string::npos)
      << reply->error;
  EXPECT_EQ(server.pinned_requests(), 0u);
  auto ok = server.handle(request(server.component(), id.substr(1), 1, 0, 8));
  ASSERT_TRUE(ok);
  EXPECT_EQ(ok->status, tp::Status::kOk) << ok->error;
}

// A request without data is a router's readiness ping: answered ok with the current version and
// no eps, before any validation or pin (it used to be a kBadRequest, logged as a warning).
TEST(score_server, a_readiness_ping_is_answered_ok_without_computing) {
  const auto& ck = checkpoints();
  ScoreServer server(policy::load_component(ck.a, 2));
  tp::ScoreRequest ping;
  ping.router_id = "router-ping";
  ping.request_id = tp::kPingRequestId;
  ping.target_components = {2};
  ASSERT_TRUE(tp::is_readiness_ping(ping));
  auto reply = server.handle(ping);
  ASSERT_TRUE(reply);
  EXPECT_EQ(reply->status, tp::Status::kOk) << reply->error;
  EXPECT_EQ(reply->request_id, tp::kPingRequestId);
  EXPECT_EQ(reply->component_index, 2u);
  EXPECT_EQ(reply->parameter_version, server.parameter_version());
  EXPECT_TRUE(reply->eps.empty());
  EXPECT_EQ(server.pinned_requests(), 0u);
  ping.target_components = {1};
  EXPECT_FALSE(server.handle(ping)) << "a ping for another component";
  // One field of data makes it a request (and a malformed one).
  ping.target_components = {2};
  ping.action_dims = {1, 16, 4};
  EXPECT_FALSE(tp::is_readiness_ping(ping));
  EXPECT_EQ(server.handle(ping)->status, tp::Status::kBadRequest);
}

}  // namespace
}  // namespace fdp::actor

namespace fdp::actor {
namespace {

// A batch whose rows are at different steps (requests that joined a router's batch in flight):
// each row is answered at its own timestep, equal to that row asked alone; a timestep list of
// the wrong length or out of the schedule is refused by name, computing nothing.
TEST(score_server, rows_are_answered_at_their_own_timesteps) {
  ScoreServer server(policy::load_component(checkpoints().a, 2));
  const auto& c = server.component();
  auto mixed = request(c, "router-a", 1, 0, 21);
  const uint32_t top = static_cast<uint32_t>(c.train_steps - 1);
  mixed.timesteps = {top, 3, 0};
  auto reply = server.handle(mixed);
  ASSERT_TRUE(reply && reply->status == tp::Status::kOk) << reply->error;
  const size_t chunk = c.shape.horizon * c.shape.action_dim;
  ASSERT_EQ(reply->eps.size(), 3 * chunk);
  for (size_t r = 0; r < 3; ++r) {
    tp::ScoreRequest alone = mixed;
    alone.timesteps.clear();
    alone.timestep = mixed.timesteps[r];
    alone.noisy_actions.assign(mixed.noisy_actions.begin() + r * chunk,
                               mixed.noisy_actions.begin() + (r + 1) * chunk);
    alone.action_dims[0] = 1;
    const size_t cd = c.shape.cond_dim;
    alone.conditioning.assign(mixed.conditioning.begin() + r * cd,
                              mixed.conditioning.begin() + (r + 1) * cd);
    alone.conditioning_dims[0] = 1;
    const auto want = eps_of(checkpoints().a, alone);
    ASSERT_EQ(want.size(), chunk);
    for (size_t i = 0; i < chunk; ++i) {
      ASSERT_NEAR(reply->eps[r * chunk + i], want[i], 1e-5) << "row " << r << " value " << i;
    }
  }

  auto short_list = mixed;
  short_list.timesteps = {top, 3};
  auto refused = server.handle(short_list);
  ASSERT_TRUE(refused);
  EXPECT_EQ(refused->status, tp::Status::kBadRequest);
  EXPECT_NE(refused->error.find("2 timesteps for a batch of 3 rows"), std::string::npos)
      << refused->error;
  EXPECT_TRUE(refused->eps.empty());

  auto outside = mixed;
  outside.timesteps = {top, top + 1, 0};
  refused = server.handle(outside);
  ASSERT_TRUE(refused);
  EXPECT_EQ(refused->status, tp::Status::kBadRequest);
  EXPECT_NE(refused->error.find(fmt::format("timesteps[1] = {} outside", top + 1)),
            std::string::npos)
      << refused->error;
}

}  // namespace
}  // namespace fdp::actor
