#pragma once
// fdp_router's process logic (DESIGN.md §3): serves ActionRequests with a Factorized Diffusion
// Policy whose components run in actor processes.
//   per request: normalise -> encoder -> c, router -> w (once), seeded noise, then its denoising
//   steps; each step of the batch in flight is one ScoreRequest to the live actors for every
//   request in it, composing their replies (RemoteScoreFunction); unnormalise; one ActionReply.
// Iteration-level batching: a request that arrives while a batch is in flight joins it at the
// next denoising step (each row carries its own timestep), instead of waiting for the whole
// batch to finish. The batch in flight (a "stream", one id towards the actors, which pin their
// weights per id) stops taking requests when what it began with changes: a component dropped,
// another actor or version announced, a streamed encoder/router version to apply. It then
// finishes its rows and the next stream begins on the new state.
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
#include <tuple>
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
  int max_batch = 32;  // requests in the batch in flight
  // Requests join the batch in flight at its next step (false: only between batches).
  bool join_in_flight = true;
  // Without joins, under concurrent load (the previous batch held several requests), wait for
  // as many requests as last time, for at most a fifth of the previous batch's service time and
  // at most this long: filling the batch costs a request at most ~20% latency. A lone client
  // never waits. 0: always serve what is queued at once. Unused with joins (a request that
  // misses a batch joins it one step later).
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
  // Components a stream's plans leave out: not live, or quarantined after missing a step
  // deadline (still probed).
  struct Availability {
    std::vector<int64_t> mask, live, quarantined;
  };
  // What a stream began with; it takes no more requests once this changes.
  struct StreamBasis {
    std::vector<std::tuple<int64_t, std::string, uint64_t>> serving;  // (index, actor, version)
    std::vector<int64_t> quarantined;
    bool operator==(const StreamBasis& o) const {
      return serving == o.serving && quarantined == o.quarantined;
    }
  };
  // A request of the batch in flight.
  struct Flight {
    Pending pending;
    ParsedRequest parsed;
    policy::ComponentPlan plan;  // its own top-k over the stream's available components
    std::vector<int64_t> ideal;  // what that would be with every component
    torch::Tensor x, cond;       // noisy actions [rows, H, A], conditioning [rows, C]
    torch::Generator noise;      // seeded by the request: a^K and DDPM's per-step noise
    size_t step = 0;             // denoising steps done
    bool lost = false;           // a step found none of its plan's components answering
  };
  // Serves `batch` and the requests that join it; answers every one of them, whatever fails.
  void serve(std::vector<Pending>& batch);
  void run_stream(std::vector<Flight>& flights);
  std::chrono::microseconds budget_of(const Pending& p) const;
  Clock::time_point deadline_of(const Pending& p) const { return p.received + budget_of(p); }
  // Answers and removes the flights from `first` on that are malformed or whose deadline passed
  // while queued; parses the others.
  void admit(std::vector<Flight>& flights, size_t first);
  // nullopt when no component is live.
  std::optional<Availability> availability();
  StreamBasis basis();
  // Whether a stream begun on `basis` may take more requests.
  bool may_join(const StreamBasis& basis);
  // Starts the parsed flights from `first` on: one encoder and router evaluation for them,
  // their plans, their initial noise; asks their components from the next step.
  void join(std::vector<Flight>& flights, size_t first, const Availability& available);
  // The flights' plans as one over the union of their components (rows in flight order), with
  // each flight's first row and the conditioning of every row.
  static policy::ComponentPlan merge(const std::vector<Flight>& flights,
                                     std::vector<int64_t>& row_of, torch::Tensor& cond);
  // The reply to a flight whose steps are done.
  void reply(const Flight& f, const Availability& available);
  void reply_error(const transport::ActionRequest& r, transport::Status status,
                   const std::string& error);
  void publish_statistics();
  void on_chunk(const transport::ParameterChunk& chunk);
  void apply_pending_modules();  // between batches
  bool modules_pending();        // streamed versions received and not applied
  // Installs a held grown router (more outputs than components) once every new component has
  // an actor serving that version or a newer one; between batches, so the switch is atomic.
  void try_grow();
  // The source component of each new index when the held grown router can be installed.
  std::optional<std::vector<int64_t>> growth_sources() const;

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
  uint64_t batch_max_ = 0, joined_ = 0, steps_ = 0;  // joined_: requests that joined in flight
  size_t last_batch_ = 0;                            // requests in the previous batch
  Clock::duration last_service_{};
  // Deadline passed before serving (answered without computing); refused with the queue full
  // (middleware threads).
  uint64_t expired_ = 0;
  std::atomic<uint64_t> refused_queue_full_{0};
  std::atomic<uint64_t> refused_bad_id_{0};  // refused on arrival: an oversized client id
  RecentSamples latency_us_, batch_sizes_;   // batch_sizes_: requests per denoising step
  Clock::time_point next_stats_;
  // Warnings peers can trigger at will: malformed requests, refused streamed versions.
  log::Limit request_log_, stream_log_;
};

}  // namespace fdp::router
