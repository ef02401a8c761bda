#pragma once
// fdp_router's process logic (DESIGN.md §3): serves ActionRequests with a Factorized Diffusion
// Policy whose components run in actor processes.
//   per batch of concurrent requests: normalise -> encoder -> c, router -> w (once), seeded
//   noise per request, then for each denoising step one ScoreRequest for the whole batch to the
//   live actors, composing their replies (RemoteScoreFunction); unnormalise; one ActionReply per
//   request.
// Every request gets exactly one reply: malformed ones a kBadRequest naming the offending
// value, requests that cannot be served a kUnavailable / kDeadlineExceeded with the reason.
// A reply is `degraded` when the components it used differ from those the full policy would
// have used (a dead, late or misbehaving actor).
// Lanes: several batches in flight at once, one serving thread each with its own router id
// (`<id>`, `<id>.1`, ...), score-request writer and reply mailbox, so a request that arrives
// while a batch waits on the actors' messaging is served at once instead of after it. Streamed
// encoder/router versions are applied with no batch in flight, so each batch sees one version.
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <shared_mutex>
#include <string>
#include <thread>
#include <vector>

#include "common/log_limit.h"
#include "common/stats.h"
#include "policy/policy.h"
#include "router_service/component_registry.h"
#include "router_service/remote_score.h"
#include "router_service/request.h"
#include "transport/parameter_stream.h"
#include "transport/participant.h"

namespace fdp::router {

struct RouterOptions {
  std::string checkpoint;
  int max_batch = 32;  // requests per denoising loop
  // Batches in flight at once (serving threads). 1: one batch at a time.
  int lanes = 2;
  static constexpr int kMaxLanes = 8;
  // Under concurrent load (the previous batch held several requests), wait for as many
  // requests as last time, for at most a fifth of the previous batch's service time and at most
  // this long: filling the batch costs a request at most ~20% latency. A lone client never
  // waits. 0: always serve what is queued at once.
  std::chrono::microseconds batch_window{5000};
  std::chrono::milliseconds step_deadline{250};       // per denoising step, for every actor
  std::chrono::milliseconds request_deadline{10000};  // when a request sets none
  // Requests waiting to be served beyond this many are refused at once (kUnavailable): a
  // flood cannot grow the queue without bound, and a client hears why instead of timing out.
  size_t max_queue = 1024;
  std::chrono::milliseconds stats_period{1000};
  int64_t steps = 0;  // denoising steps; 0: the checkpoint's config
  bool ddpm = false;  // DDPM instead of the config's sampler
  // Ed25519 public key (PEM) of the learner: only streamed versions it signed are taken.
  // Empty: unsigned versions are taken too.
  std::string learner_key;
};

class RouterService {
 public:
  RouterService(const RouterOptions& options, std::shared_ptr<transport::Participant> participant);
  ~RouterService();
  RouterService(const RouterService&) = delete;
  RouterService& operator=(const RouterService&) = delete;

  const std::string& id() const { return id_; }
  int64_t num_components() const { return policy_.num_components(); }

  // Serves until stop() (the lanes' threads; the calling thread publishes statistics and
  // applies streamed versions while idle); then answers what is still queued with kUnavailable
  // and returns.
  void run();
  void stop();  // thread-safe

 private:
  using Clock = std::chrono::steady_clock;
  struct Pending {
    transport::ActionRequest request;
    Clock::time_point received;
  };
  // One serving thread: its own router id, score-request writer and reply mailbox.
  struct Lane {
    std::string id;
    ReplyMailbox mailbox;
    std::unique_ptr<RemoteScoreFunction> score;
    std::thread thread;
  };
  void on_request(const transport::ActionRequest& r);
  void on_score_reply(const transport::ScoreReply& r);
  void serve_lane(Lane& lane);
  // The next batch: waits for a request (at most a statistics period; empty then) and, under
  // concurrent load, a little to fill the batch (RouterOptions::batch_window).
  std::vector<Pending> next_batch();
  void serve(Lane& lane, std::vector<Pending>& batch);
  // serve()'s stages. The requests of a batch that will be computed, with their observations.
  struct Admitted {
    std::vector<Pending*> requests;
    std::vector<ParsedRequest> parsed;
    std::vector<int64_t> rows;  // per request
  };
  // Components the batch's plan leaves out: not live, or quarantined after missing a step
  // deadline (still probed).
  struct Availability {
    std::vector<int64_t> mask, live, quarantined;
  };
  // Each request's plan (its own top-k over the available components), what it would be with
  // every component, and their union, which the denoising loop runs.
  struct BatchPlan {
    std::vector<policy::ComponentPlan> per_request;
    std::vector<std::vector<int64_t>> ideal;
    policy::ComponentPlan merged;
  };
  std::chrono::microseconds budget_of(const Pending& p) const;
  Clock::time_point deadline_of(const Pending& p) const { return p.received + budget_of(p); }
  // Answers malformed requests and those whose deadline passed while queued; admits the rest.
  Admitted admit(std::vector<Pending>& batch);
  // Empty (and every admitted request answered kUnavailable) when no component is live.
  std::optional<Availability> availability(RemoteScoreFunction& score, const Admitted& admitted);
  BatchPlan plan_batch(const torch::Tensor& weights, const Admitted& admitted,
                       const Availability& available);
  // One reply per admitted request from the sampled actions (rows in admission order).
  void reply_all(const RemoteScoreFunction& score, const Admitted& admitted, const BatchPlan& plan,
                 const Availability& available, const torch::Tensor& actions);
  void reply_error(const transport::ActionRequest& r, transport::Status status,
                   const std::string& error);
  void publish_statistics();
  void on_chunk(const transport::ParameterChunk& chunk);
  // Streamed versions waiting (or a held grown router that can be installed now); requires
  // model_mutex_ (shared).
  bool updates_waiting();
  // Applies them with no batch in flight (takes model_mutex_ exclusively).
  void apply_updates();
  void apply_pending_modules();  // requires model_mutex_ (exclusive)
  // A held grown router (more outputs than components) can be installed once every new
  // component has an actor serving that version or a newer one: then the architecture source of
  // each new component and who serves it. Requires model_mutex_.
  struct Growth {
    std::vector<int64_t> sources;
    std::vector<std::string> actors;
  };
  std::optional<Growth> growth_ready() const;
  void try_grow();  // requires model_mutex_ (exclusive)

  // One router per domain and topic prefix: the other routers' action-reply writers, discovered
  // while the checkpoint loads (declared before policy_ so it exists first). A second router
  // would answer every request too (duplicated work, first reply wins), so it refuses to start.
  void refuse_if_another_router();

  RouterOptions options_;
  std::string id_;
  transport::Reader<transport::ActionReply> other_routers_;
  policy::Policy policy_;
  std::shared_ptr<transport::Participant> participant_;
  ComponentRegistry registry_;
  transport::Writer<transport::ActionReply> replies_;
  transport::Writer<transport::Statistics> statistics_;
  std::shared_ptr<ScoreRecords> records_;     // shared by the lanes
  std::vector<std::unique_ptr<Lane>> lanes_;  // fixed at construction
  transport::Reader<transport::ScoreReply> score_replies_;
  transport::Reader<transport::ComponentAnnouncement> announcements_;
  transport::Reader<transport::ActionRequest> requests_;
  transport::Reader<transport::ParameterChunk> parameters_;

  std::mutex queue_mutex_;
  std::condition_variable queue_cv_, stop_cv_;
  std::deque<Pending> queue_;
  std::atomic<bool> stopping_{false};
  size_t last_batch_ = 0;           // requests in the previous batch (queue_mutex_)
  Clock::duration last_service_{};  // its service time (queue_mutex_)

  // What a batch reads of the policy (shared) and what a streamed version changes (exclusive:
  // no batch in flight). Guards policy_, module_versions_, pending_growth_, updates_applied_,
  // growths_.
  std::shared_mutex model_mutex_;
  // Streamed encoder / router versions, applied between batches.
  std::mutex modules_mutex_;
  transport::ChunkAssembler assembler_;
  std::vector<policy::checkpoint::Module> pending_modules_;
  std::map<std::string, uint64_t> module_versions_;
  uint64_t updates_applied_ = 0, updates_rejected_ = 0;
  std::optional<policy::checkpoint::Module> pending_growth_;
  uint64_t growths_ = 0;

  // Statistics, counted by every lane.
  std::atomic<uint64_t> batch_id_{0};
  std::atomic<uint64_t> requests_total_{0}, ok_{0}, degraded_{0}, failed_{0}, bad_requests_{0};
  // Deadline passed before serving (answered without computing); refused with the queue full
  // (middleware threads).
  std::atomic<uint64_t> expired_{0};
  std::atomic<uint64_t> refused_queue_full_{0};
  std::atomic<uint64_t> refused_bad_id_{0};  // refused on arrival: an oversized client id
  std::mutex samples_mutex_;                 // guards the four below
  RecentSamples latency_us_, batch_sizes_;
  uint64_t batch_max_ = 0;
  int in_flight_ = 0, in_flight_max_ = 0;  // batches being served (now, at most so far)
  // Warnings peers can trigger at will: malformed requests, refused streamed versions.
  log::Limit request_log_, stream_log_;
};

}  // namespace fdp::router
