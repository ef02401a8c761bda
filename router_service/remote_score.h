#pragma once
// RemoteScoreFunction: the sampler's ScoreFunction backed by actor processes. Each denoising
// step publishes one ScoreRequest for the whole batch (each row at its own timestep when rows
// joined at different steps) and composes the ScoreReplies that arrive before the step
// deadline. A component that misses the deadline, dies, answers with an error or sends only
// invalid replies is left out for the rest of the batch, and the weights of the others are
// rescaled to keep each sample's total weight (softmax: renormalised to 1).
// Invalid replies (wrong length, NaN/Inf, unknown component, stale parameter version) are
// dropped and counted; they never reach the composition.
//
// Quarantine: a component that misses a step deadline (having answered before) is also left out
// of the batches that follow (the router masks it, as if it were not live), so a slow or stopped
// actor costs one missed step, not one per batch. It stays a probe: every batch still sends it its
// steps without waiting for it, and a valid reply within the step deadline readmits it from the
// next batch. Each step carries its deadline, so an actor that wakes up late skips expired work.
#include <torch/torch.h>

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <map>
#include <mutex>
#include <set>
#include <string>
#include <vector>

#include "common/log_limit.h"
#include "common/stats.h"
#include "policy/diffusion/sampler.h"
#include "router_service/component_registry.h"
#include "router_service/reply_check.h"
#include "transport/participant.h"

namespace fdp::router {

// Why replies were discarded; published in the router's statistics.
struct DropCounters {
  uint64_t wrong_length = 0, non_finite = 0, unknown_component = 0, stale_version = 0,
           error_status = 0, late = 0, duplicate = 0, missed_deadline = 0, probe_replies = 0;
  uint64_t total() const {
    return wrong_length + non_finite + unknown_component + stale_version + error_status + late +
           duplicate;
  }
};

// Score replies as they arrive (filled from the middleware callback, drained by the loop).
// Bounded: nobody drains it while the router is idle, and any peer can publish replies; beyond
// kMaxItems the oldest are discarded (and counted). Replies addressed to another router id are
// not held at all (counted): every router's replies reach every router's reader, and held they
// would push this router's own replies out.
class ReplyMailbox {
 public:
  struct Item {
    transport::ScoreReply reply;
    std::chrono::steady_clock::time_point received;
  };
  static constexpr size_t kMaxItems = 4096;
  explicit ReplyMailbox(std::string router_id) : router_id_(std::move(router_id)) {}
  void push(const transport::ScoreReply& r);
  // Waits until an item arrives, `wake()` is called, or `until`; returns what has arrived.
  std::deque<Item> wait(std::chrono::steady_clock::time_point until);
  void wake();
  // Discards what is held (replies to batches that are over); returns how many.
  size_t clear();
  size_t size();
  uint64_t overflowed();  // discarded because the mailbox was full
  uint64_t for_other_routers() const { return for_other_routers_; }  // refused: another router's

 private:
  const std::string router_id_;
  std::mutex mutex_;
  std::condition_variable cv_;
  std::deque<Item> items_;
  bool woken_ = false;
  uint64_t overflowed_ = 0;
  std::atomic<uint64_t> for_other_routers_{0};
};

class RemoteScoreFunction : public policy::ScoreFunction {
 public:
  RemoteScoreFunction(std::string router_id, transport::Writer<transport::ScoreRequest> requests,
                      ReplyMailbox& mailbox, const ComponentRegistry& registry,
                      std::chrono::milliseconds step_deadline, bool renormalise);

  // Discovery is asynchronous and runs per endpoint pair: an actor's announcement can arrive
  // before this router's request writer has matched the actor's request reader, or the actor's
  // reply writer our reply reader, and a step sent then is lost (the actor would be dropped from
  // its first batch). So before a batch, every live component whose actor has not yet answered
  // this router gets readiness pings until it answers; waits for that at most `timeout` per
  // actor, over all batches (one that never answers is asked anyway, and may miss the step).
  void wait_until_ready(const std::vector<int64_t>& live, std::chrono::milliseconds timeout);
  // Starts a batch: ask `components` (live at its start) until `deadline` at the latest, and
  // probe the quarantined components among `live` (sent every step, never waited for). The
  // versions announced now are the batch's: a reply older than its component's is stale.
  void begin(uint64_t batch_id, const std::vector<int64_t>& components,
             std::chrono::steady_clock::time_point deadline, const std::vector<int64_t>& live = {});
  // Rows joined the batch: also ask `components` (but none dropped earlier in the batch) from
  // the next step, and wait until `deadline` at least.
  void extend(const std::vector<int64_t>& components,
              std::chrono::steady_clock::time_point deadline);
  // Rows left: ask only these of the components asked (not a drop: no row needs the others).
  void retain(const std::set<int64_t>& components);
  // Components left out of batches since they missed a step deadline (until a probe answers in
  // time, or another actor serves the component: checked here), with the actor that missed it.
  const std::map<int64_t, std::string>& quarantined();

  torch::Tensor compose_step(const torch::Tensor& x, int64_t timestep, const torch::Tensor& cond,
                             const policy::ComponentPlan& plan) override;
  // The same with a timestep per row of x.
  torch::Tensor compose_rows(const torch::Tensor& x, const std::vector<int64_t>& timesteps,
                             const torch::Tensor& cond, const policy::ComponentPlan& plan);
  // Raw eps of every component in `components` (all must answer; throws otherwise).
  torch::Tensor operator()(const torch::Tensor& x, int64_t timestep, const torch::Tensor& cond,
                           const std::vector<int64_t>& components) override;

  // After the batch: components that answered every step, with their parameter versions.
  const std::map<int64_t, uint64_t>& versions() const { return flight_.versions; }
  const std::set<int64_t>& dropped() const { return flight_.dropped; }
  // Rows of the last composed step that had none of their plan's components: a sample that
  // loses one step's score is invalid.
  const std::set<int64_t>& lost_rows() const { return lost_rows_; }
  // Why components were dropped, for the reply's error text and the log.
  const std::vector<std::string>& events() const { return events_; }

  DropCounters& drops() { return drops_; }
  // Reply time (request written -> reply received) of each component.
  std::map<int64_t, RecentSamples>& reply_times() { return reply_times_; }
  // Whole step (request written -> last reply), for steps every asked component answered.
  RecentSamples& step_times() { return step_times_; }

 private:
  // Publishes the step and collects valid eps per component until all answered or deadline.
  // (Each reply's eps as it arrived, [B, H, A] row-major.)
  std::map<int64_t, std::vector<float>> run_step(const torch::Tensor& x,
                                                 const std::vector<int64_t>& timesteps,
                                                 const torch::Tensor& cond);
  void drop(int64_t component, const std::string& why);
  // A reply to a readiness ping: its actor is ready.
  void ping_reply(const transport::ScoreReply& r);
  // A quarantined component's reply: readmits it when valid and within the step deadline.
  void probe_reply(const transport::ScoreReply& r, std::chrono::steady_clock::time_point received);

  transport::Writer<transport::ScoreRequest> requests_;
  ReplyMailbox& mailbox_;
  const ComponentRegistry& registry_;
  std::chrono::milliseconds step_deadline_;
  bool renormalise_;  // softmax weights: rescale the survivors to sum 1; raw: keep them

  // This batch's step: what replies are checked against (router id, batch, step, who was
  // asked, who answered, versions announced at the batch's start and answered since: a reply
  // older than its announced version comes from weights the actor had already replaced; one
  // announced mid-batch does not count, the actor answers a batch on the version it began with).
  StepInFlight flight_;
  std::chrono::steady_clock::time_point deadline_;
  std::map<int64_t, std::string> quarantined_;  // across batches: component -> actor id
  std::map<int64_t, std::string> ready_;        // answered a ping: component -> actor id
  struct Pinging {
    std::string actor_id;
    std::chrono::steady_clock::time_point since;
    bool gave_up = false;
  };
  std::map<int64_t, Pinging> pinging_;  // not ready yet
  std::vector<std::chrono::steady_clock::time_point> step_sent_;
  std::set<int64_t> lost_rows_;
  std::vector<std::string> events_;
  transport::ScoreRequest step_request_;  // reused: see run_step

  DropCounters drops_;
  log::Limit reply_log_;  // dropped replies: a peer can send them at will
  std::map<int64_t, RecentSamples> reply_times_;
  RecentSamples step_times_;
};

}  // namespace fdp::router
