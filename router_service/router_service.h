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
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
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

  // Serves on the calling thread until stop(); then answers what is still queued with
  // kUnavailable and returns.
  void run();
  void stop();  // thread-safe

 private:
  using Clock = std::chrono::steady_clock;
  struct Pending {
    transport::ActionRequest request;
    Clock::time_point received;
  };
  void on_request(const transport::ActionRequest& r);
  void serve(std::vector<Pending>& batch);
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
  std::optional<Availability> availability(const Admitted& admitted);
  BatchPlan plan_batch(const torch::Tensor& weights, const Admitted& admitted,
                       const Availability& available);
  // One reply per admitted request from the sampled actions (rows in admission order).
  void reply_all(const Admitted& admitted, const BatchPlan& plan, const Availability& available,
                 const torch::Tensor& actions);
  void reply_error(const transport::ActionRequest& r, transport::Status status,
                   const std::string& error);
  void publish_statistics();
  void on_chunk(const transport::ParameterChunk& chunk);
  void apply_pending_modules();  // between batches
  // Installs a held grown router (more outputs than components) once every new component has
  // an actor serving that version or a newer one; between batches, so the switch is atomic.
  void try_grow();

  // One router per domain and topic prefix: the other routers' action-reply writers, discovered
  // while the checkpoint loads (declared before policy_ so it exists first). A second router
  // would answer every request too (duplicated work, first reply wins), so it refuses to start.
  void refuse_if_another_router();
  // How long discovery gets, from the reader's creation, before no match means no other router.
  static constexpr std::chrono::milliseconds kDiscoveryGrace{1000};

  RouterOptions options_;
  std::string id_;
  Clock::time_point looking_since_ = Clock::now();  // other_routers_'s creation
  transport::Reader<transport::ActionReply> other_routers_;
  policy::Policy policy_;
  std::shared_ptr<transport::Participant> participant_;
  ComponentRegistry registry_;
  ReplyMailbox mailbox_;
  transport::Writer<transport::ActionReply> replies_;
  transport::Writer<transport::Statistics> statistics_;
  std::unique_ptr<RemoteScoreFunction> score_;
  transport::Reader<transport::ScoreReply> score_replies_;
  transport::Reader<transport::ComponentAnnouncement> announcements_;
  transport::Reader<transport::ActionRequest> requests_;
  transport::Reader<transport::ParameterChunk> parameters_;

  std::mutex queue_mutex_;
  std::condition_variable queue_cv_;
  std::deque<Pending> queue_;
  std::atomic<bool> stopping_{false};

  // Streamed encoder / router versions, applied between batches.
  std::mutex modules_mutex_;
  transport::ChunkAssembler assembler_;
  std::vector<policy::checkpoint::Module> pending_modules_;
  std::map<std::string, uint64_t> module_versions_;
  uint64_t updates_applied_ = 0, updates_rejected_ = 0;
  std::optional<policy::checkpoint::Module> pending_growth_;  // serving thread only
  uint64_t growths_ = 0;

  // Serving-thread statistics.
  uint64_t batch_id_ = 0;
  uint64_t requests_total_ = 0, ok_ = 0, degraded_ = 0, failed_ = 0, bad_requests_ = 0;
  uint64_t batch_rows_sum_ = 0, batch_max_ = 0;
  size_t last_batch_ = 0;  // requests in the previous batch
  Clock::duration last_service_{};
  // Deadline passed before serving (answered without computing); refused with the queue full
  // (middleware threads).
  uint64_t expired_ = 0;
  std::atomic<uint64_t> refused_queue_full_{0};
  std::atomic<uint64_t> refused_bad_id_{0};  // refused on arrival: an oversized client id
  RecentSamples latency_us_, batch_sizes_;
  // Warnings peers can trigger at will: malformed requests, refused streamed versions.
  log::Limit request_log_, stream_log_;
};

}  // namespace fdp::router
