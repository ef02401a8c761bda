// RemoteScoreFunction's reply checks, deterministically: the replies are put in its mailbox by
// the test (no actor process, so no timing), the score requests go out on a real participant.
// Domain 121.
#include <gtest/gtest.h>
#include <unistd.h>

#include <atomic>
#include <thread>

#include "router_service/component_registry.h"
#include "router_service/remote_score.h"

namespace fdp::router {
namespace {

namespace tp = fdp::transport;
using namespace std::chrono_literals;
constexpr uint64_t kHash = 0xabcdef;
const std::string kRouter = "router-test";

tp::ComponentAnnouncement announcement(uint64_t version, const std::string& actor = "actor0-test",
                                       uint32_t component = 0) {
  tp::ComponentAnnouncement a;
  a.component_index = component;
  a.architecture_hash = kHash;
  a.parameter_version = version;
  a.state = tp::ComponentState::kServing;
  a.actor_id = actor;
  return a;
}

tp::ScoreReply reply(uint64_t batch, uint32_t step, uint64_t version, const torch::Tensor& x,
                     float value, uint32_t component = 0) {
  tp::ScoreReply r;
  r.router_id = kRouter;
  r.request_id = batch;
  r.step_index = step;
  r.component_index = component;
  r.parameter_version = version;
  r.eps.assign(x.numel(), value);
  r.eps_dims.assign(x.sizes().begin(), x.sizes().end());
  return r;
}

struct Fixture {
  std::shared_ptr<tp::Participant> participant;
  ReplyMailbox mailbox{kRouter};
  ComponentRegistry registry;
  std::unique_ptr<RemoteScoreFunction> score;
  torch::Tensor x = torch::zeros({1, 16, 4}), cond = torch::zeros({1, 8});
  explicit Fixture(size_t components = 1) : registry(std::vector<uint64_t>(components, kHash)) {
    tp::ParticipantOptions o;
    o.topic_prefix = fmt::format("p{}_remote_score_", getpid());
    participant = tp::make_participant(tp::Vendor::kCycloneDds, 121, o);
    score = std::make_unique<RemoteScoreFunction>(
        kRouter, participant->create_writer<tp::ScoreRequest>(), mailbox, registry, 300ms, true);
  }
};

// An actor answers a request in progress on the version it began with, and announces a newer
// version as soon as it has one: that announcement, arriving mid-batch, must not turn the
// batch's remaining replies into "stale" ones (the batch would lose the component and wait out
// every step deadline). Before the fix the step-1 reply was dropped and operator() threw.
TEST(remote_score, a_version_announced_mid_batch_does_not_drop_the_batch_s_replies) {
  Fixture f;
  f.registry.on_announcement(announcement(5), tp::SampleInfo{});
  f.score->begin(1, {0}, std::chrono::steady_clock::now() + 10s);
  f.mailbox.push(reply(1, 0, 5, f.x, 0.25f));
  auto eps0 = (*f.score)(f.x, 10, f.cond, {0});
  EXPECT_FLOAT_EQ(eps0.flatten()[0].item<float>(), 0.25f);

  f.registry.on_announcement(announcement(6), tp::SampleInfo{});  // swapped in by the actor
  f.mailbox.push(reply(1, 1, 5, f.x, 0.5f));                      // the batch's own version
  auto eps1 = (*f.score)(f.x, 9, f.cond, {0});
  EXPECT_FLOAT_EQ(eps1.flatten()[0].item<float>(), 0.5f);
  EXPECT_EQ(f.score->drops().stale_version, 0u);
  EXPECT_TRUE(f.score->dropped().empty());
  EXPECT_EQ(f.score->versions().at(0), 5u);
}

// A batch begun after version 6 was announced refuses a version-5 reply (an actor still on
// weights it had already replaced), and one that changes version mid-batch.
TEST(remote_score, replies_older_than_announced_or_changing_version_are_stale) {
  Fixture f;
  f.registry.on_announcement(announcement(6), tp::SampleInfo{});
  f.score->begin(2, {0}, std::chrono::steady_clock::now() + 10s);
  f.mailbox.push(reply(2, 0, 5, f.x, 0.25f));
  EXPECT_THROW((*f.score)(f.x, 10, f.cond, {0}), std::exception);
  EXPECT_EQ(f.score->drops().stale_version, 1u);
  EXPECT_EQ(f.score->dropped().count(0), 1u);

  f.score->begin(3, {0}, std::chrono::steady_clock::now() + 10s);
  f.mailbox.push(reply(3, 0, 6, f.x, 0.25f));
  (*f.score)(f.x, 10, f.cond, {0});
  f.mailbox.push(reply(3, 1, 7, f.x, 0.25f));  // not the version this batch began with
  EXPECT_THROW((*f.score)(f.x, 9, f.cond, {0}), std::exception);
  EXPECT_EQ(f.score->drops().stale_version, 2u);
}

// The composed score is sum_i w_i eps_i over the replies, and when a component does not answer
// the others' weights are rescaled to keep each row's total; a row whose plan only had the
// missing component is lost. Closed-form values: eps 0.4 and -0.2 everywhere.
TEST(remote_score, composes_the_replies_and_rescales_the_survivors_of_a_missing_component) {
  Fixture f(2);
  const auto x = torch::zeros({2, 16, 4});
  const auto cond = torch::zeros({2, 8});
  f.registry.on_announcement(announcement(5, "actor0-test", 0), tp::SampleInfo{});
  f.registry.on_announcement(announcement(5, "actor1-test", 1), tp::SampleInfo{});
  policy::ComponentPlan plan{{0, 1}, torch::tensor({0.25f, 0.75f, 0.5f, 0.5f}).reshape({2, 2})};

  f.score->begin(7, {0, 1}, std::chrono::steady_clock::now() + 10s);
  f.mailbox.push(reply(7, 0, 5, x, 0.4f, 0));
  f.mailbox.push(reply(7, 0, 5, x, -0.2f, 1));
  auto both = f.score->compose_step(x, 10, cond, plan);
  ASSERT_EQ(both.sizes(), x.sizes());
  EXPECT_NEAR(both[0].max().item<float>(), 0.25f * 0.4f - 0.75f * 0.2f, 1e-7);
  EXPECT_NEAR(both[0].min().item<float>(), 0.25f * 0.4f - 0.75f * 0.2f, 1e-7);
  EXPECT_NEAR(both[1].max().item<float>(), 0.5f * 0.4f - 0.5f * 0.2f, 1e-7);
  EXPECT_TRUE(f.score->lost_rows().empty());

  // Component 1 drains during the next batch: row 0 keeps 0.25 + 0.75 on component 0.
  policy::ComponentPlan lopsided{{0, 1}, torch::tensor({0.25f, 0.75f, 0.f, 1.f}).reshape({2, 2})};
  f.score->begin(8, {0, 1}, std::chrono::steady_clock::now() + 10s);
  f.mailbox.push(reply(8, 0, 5, x, 0.4f, 0));
  tp::ComponentAnnouncement gone = announcement(5, "actor1-test", 1);
  gone.state = tp::ComponentState::kDraining;
  f.registry.on_announcement(gone, tp::SampleInfo{});
  auto one = f.score->compose_step(x, 10, cond, lopsided);
  EXPECT_EQ(f.score->dropped(), std::set<int64_t>{1});
  EXPECT_NEAR(one[0].min().item<float>(), 0.4f, 1e-7);
  EXPECT_NEAR(one[0].max().item<float>(), 0.4f, 1e-7);
  EXPECT_EQ(one[1].abs().max().item<float>(), 0.f) << "row 1 had only component 1";
  EXPECT_EQ(f.score->lost_rows(), std::set<int64_t>{1});
}

// Replies nobody waits for (an idle router; any peer may publish them) are held up to
// ReplyMailbox::kMaxItems, oldest discarded first and counted, and a batch begins with an empty
// mailbox. Before, the mailbox grew without bound between batches.
TEST(remote_score, the_reply_mailbox_is_bounded_and_emptied_when_a_batch_begins) {
  Fixture f;
  const size_t n = ReplyMailbox::kMaxItems + 10;
  for (size_t i = 0; i < n; ++i) f.mailbox.push(reply(99, 0, 5, f.x, float(i)));
  EXPECT_EQ(f.mailbox.size(), ReplyMailbox::kMaxItems);
  EXPECT_EQ(f.mailbox.overflowed(), 10u);
  auto held = f.mailbox.wait(std::chrono::steady_clock::now());
  ASSERT_EQ(held.size(), ReplyMailbox::kMaxItems);
  EXPECT_FLOAT_EQ(held.front().reply.eps[0], 10.f) << "the oldest are the ones discarded";
  for (size_t i = 0; i < 5; ++i) f.mailbox.push(reply(99, 0, 5, f.x, 0.f));
  f.registry.on_announcement(announcement(5), tp::SampleInfo{});
  f.score->begin(100, {0}, std::chrono::steady_clock::now() + 10s);
  EXPECT_EQ(f.mailbox.size(), 0u);
}

// Every router's score replies reach every router's reader, and any peer may publish replies
// naming another router. Those are not held, so a flood of them cannot push out this router's
// own reply to the step in flight. Before, they filled the mailbox and the oldest (the genuine
// reply) was discarded: the component missed the step.
TEST(remote_score, replies_to_another_router_are_not_held_and_push_out_nothing) {
  Fixture f;
  f.registry.on_announcement(announcement(5), tp::SampleInfo{});
  f.score->begin(1, {0}, std::chrono::steady_clock::now() + 10s);
  f.mailbox.push(reply(1, 0, 5, f.x, 0.25f));
  auto foreign = reply(1, 0, 5, f.x, 9.f);
  foreign.router_id = "router-other";
  const size_t n = ReplyMailbox::kMaxItems + 100;
  for (size_t i = 0; i < n; ++i) f.mailbox.push(foreign);
  EXPECT_EQ(f.mailbox.size(), 1u);
  EXPECT_EQ(f.mailbox.for_other_routers(), n);
  EXPECT_EQ(f.mailbox.overflowed(), 0u);
  auto eps = (*f.score)(f.x, 10, f.cond, {0});
  EXPECT_FLOAT_EQ(eps.flatten()[0].item<float>(), 0.25f);
  EXPECT_EQ(f.score->drops().missed_deadline, 0u);
}

// An actor announced but not yet reachable (its request reader not matched to our writer, or
// its reply writer to our reader) would lose the first step of the first batch, and be dropped
// from it. Before a batch the router pings each live actor that has not answered it yet until
// it does: once per actor, bounded by the timeout, again for a new actor of the component.
// Before, the router waited only for a count of matched readers, and a graph's first reply
// came back degraded now and then.
TEST(remote_score, a_new_actor_is_pinged_until_it_answers_once) {
  Fixture f;
  std::atomic<int> pings{0};
  std::atomic<bool> answer{false};
  tp::ReaderCallbacks<tp::ScoreRequest> cb;
  cb.on_data = [&](const tp::ScoreRequest& r, const tp::SampleInfo&) {
    if (!tp::is_readiness_ping(r) || r.request_id != tp::kPingRequestId) return;
    if (r.target_components != std::vector<uint32_t>{0}) return;
    if (++pings > 2 && answer) {  // the first pings are "lost"
      tp::ScoreReply rep;
      rep.router_id = r.router_id;
      rep.request_id = r.request_id;
      rep.component_index = 0;
      rep.parameter_version = 5;
      f.mailbox.push(rep);
    }
  };
  auto reader = f.participant->create_reader<tp::ScoreRequest>(cb);
  ASSERT_TRUE(reader.wait_for_matched(1, 10s));

  // Nobody answers: the wait ends at the timeout, and is not repeated for the same actor.
  f.registry.on_announcement(announcement(5), tp::SampleInfo{});
  auto t0 = std::chrono::steady_clock::now();
  f.score->wait_until_ready({0}, 300ms);
  EXPECT_GE(std::chrono::steady_clock::now() - t0, 300ms);
  EXPECT_GE(pings.load(), 3);
  t0 = std::chrono::steady_clock::now();
  f.score->wait_until_ready({0}, 300ms);
  EXPECT_LT(std::chrono::steady_clock::now() - t0, 100ms);

  // A new actor for the component is pinged until its answer, which ends the wait.
  answer = true;
  pings = 0;
  f.registry.on_announcement(announcement(5, "actor0-restarted"), tp::SampleInfo{});
  t0 = std::chrono::steady_clock::now();
  f.score->wait_until_ready({0}, 10s);
  EXPECT_LT(std::chrono::steady_clock::now() - t0, 5s);
  EXPECT_GE(pings.load(), 3);
  std::this_thread::sleep_for(100ms);  // pings in flight arrive
  const int after = pings;
  f.score->wait_until_ready({0}, 10s);  // ready: no more pings
  std::this_thread::sleep_for(100ms);
  EXPECT_EQ(pings.load(), after);
}

// What a peer announces is kept only within bounds: an index from kMaxComponents on (a hostile
// peer could invent 2^32 of them) or an actor id or host longer than kMaxIdBytes is refused and
// counted, and leaves no entry; a disposal of a far index is refused by its key alone.
TEST(component_registry, announcements_out_of_bounds_are_refused_and_counted) {
  ComponentRegistry registry{{kHash}};
  auto far = announcement(1);
  far.component_index = tp::kMaxComponents;
  registry.on_announcement(far, tp::SampleInfo{});
  EXPECT_FALSE(registry.serving(tp::kMaxComponents));
  tp::SampleInfo disposal;
  disposal.valid_data = false;
  disposal.instance_state = tp::InstanceState::kDisposed;
  registry.on_announcement(far, disposal);
  registry.on_announcement(announcement(1, std::string(tp::kMaxIdBytes + 1, 'a')),
                           tp::SampleInfo{});
  auto long_host = announcement(1);
  long_host.host = std::string(tp::kMaxIdBytes + 1, 'h');
  registry.on_announcement(long_host, tp::SampleInfo{});
  EXPECT_EQ(registry.refused(), 4u);
  EXPECT_TRUE(registry.live().empty());
  EXPECT_FALSE(registry.serving(0));

  // At the bounds, both are kept.
  auto edge = announcement(2, std::string(tp::kMaxIdBytes, 'a'));
  edge.host = std::string(tp::kMaxIdBytes, 'h');
  registry.on_announcement(edge, tp::SampleInfo{});
  ASSERT_EQ(registry.live().size(), 1u);
  EXPECT_EQ(registry.live()[0].parameter_version, 2u);
  auto last = announcement(3);
  last.component_index = tp::kMaxComponents - 1;
  registry.on_announcement(last, tp::SampleInfo{});
  EXPECT_TRUE(registry.serving(tp::kMaxComponents - 1));
  EXPECT_EQ(registry.refused(), 4u);
}

}  // namespace
}  // namespace fdp::router
