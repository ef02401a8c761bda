#pragma once
// RouterPolicy: a Policy whose action chunks come from the router service (fdp_router) over DDS
// (DESIGN.md §3). No LibTorch: only fdp::sim and fdp::transport.
//
//   auto link = std::make_shared<RouterLink>(flags.make_participant("sim", "sim"));
//   RouterPolicy policy(link, {});        // one per environment / thread
//   policy.reset(task, seed);
//   auto chunk = policy.act(history);     // one ActionRequest, its ActionReply's rows
//
// Protocol (idl/fdp.idl, ActionRequest / ActionReply on the default topics):
// - request: client_id (unique per process and policy instance), request_id (increasing per
//   client), task_id, observation [n_obs_steps, kObsDim] floats oldest first, the RGB history
//   [n_obs_steps, H, W, 3] when every observation carries an image of one size, seed =
//   request_seed(episode seed, index of the act() call in the episode) (the same episode seeds
//   give the same requests), top_k, deadline_us, sent_time_ns (system clock).
// - reply: every client hears every reply; a policy takes the replies with its client_id and a
//   request id of its current act() call (a retry keeps the observation and the seed, so the
//   late answer to an earlier attempt is as good as the answer to the last). Replies to earlier
//   act() calls are late or duplicates: ignored and counted (RouterStats::stale).
//   status kOk: rows [execute_from, execute_from + execute_count) of the chunk
//   [horizon, kActionDim] are executed in order; degraded replies are valid (counted).
//   kUnavailable (a router restarting, or without live components yet) is asked again with
//   back-off (100 ms doubling, at most request_timeout) within the total budget of
//   (retries + 1) request timeouts, then an error with the router's reason.
//   Any other status, or a malformed chunk, is an fdp::InputError naming the values.
// - acting ahead (options.act_ahead = N > 0, Policy::act_ahead): the runner calls begin_act,
//   which sends the request, when N actions of the current chunk remain, and finish_act(N)
//   once they are executed; the executed rows are then [execute_from + N, execute_from + N +
//   execute_count), cut at the horizon (the first N were for the steps already taken).
// - no reply within request_timeout: the request is sent again with a new request id, up to
//   `retries` times, then an error naming the domain, topic and the time waited.
// - before the first request the link waits (up to wait_router) for a reader of ActionRequest:
//   "no router on domain D" otherwise. The router's reply writer may discover this process's
//   reader a moment later than we see the match; a reply written before that is lost and the
//   first request is answered only after a timeout and resend (seen with a Cyclone DDS
//   responder and a Fast DDS client, about one start in three in a test).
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

#include "sim_worker/policy.h"
#include "transport/participant.h"

namespace fdp::sim::remote {

struct RouterPolicyOptions {
  int n_obs_steps = 2;       // observations per request (Diffusion Policy: 2)
  uint32_t top_k = 0;        // components the router may use (0: all)
  uint32_t deadline_us = 0;  // router's time budget per request (0: the router's default)
  std::chrono::milliseconds request_timeout{5000};  // wait for one reply
  int retries = 2;                                  // resends after a timeout
  std::chrono::milliseconds wait_router{10000};     // wait for a router before the first request
  // Ask for the next chunk when this many actions of the current one remain (Policy::
  // act_ahead); 0: when none remain. Must leave the chunk's executed rows inside its horizon.
  int act_ahead = 0;
};

struct RouterStats {
  uint64_t requests = 0;           // act() calls answered
  uint64_t sent = 0;               // ActionRequests written (requests plus retries)
  uint64_t retries = 0;            // resends after a timeout
  uint64_t degraded = 0;           // answers marked degraded
  uint64_t stale = 0;              // replies to an earlier act() call (late or duplicate), ignored
  std::vector<double> latency_us;  // round trip of each answered request (send to reply)

  // q in [0, 1]; microseconds, nearest rank; 0 without samples.
  double latency_percentile(double q) const;
  void merge(const RouterStats& other);
};

class RouterPolicy;

// The DDS side shared by every RouterPolicy of a process: one ActionRequest writer, one
// ActionReply reader whose callback hands each reply to the policy whose client id it carries
// (replies for other clients are dropped), and an EpisodeResult writer. Thread-safe.
class RouterLink {
 public:
  // client_prefix: client ids are "<prefix>-<n>"; empty: "sim-<host>-<pid>".
  explicit RouterLink(std::shared_ptr<transport::Participant> participant,
                      std::string client_prefix = "");
  ~RouterLink();
  RouterLink(const RouterLink&) = delete;
  RouterLink& operator=(const RouterLink&) = delete;

  // Waits until the ActionRequest writer is matched by a reader (and, within the same bound,
  // the ActionReply reader by a writer). Done once; fails with "no router on domain D ..." when
  // no reader matched within `timeout`.
  void wait_for_router(std::chrono::milliseconds timeout);
  // One EpisodeResult on the default topic. The transport cannot wait for acknowledgements, so
  // the link's destructor lingers briefly when results went to matched readers.
  void publish(const transport::EpisodeResult& result);
  // Statistics of every policy of this link destroyed so far.
  RouterStats stats() const;
  // Replies heard for client ids of no policy of this link.
  uint64_t foreign_replies() const;
  // "domain D (vendor), topic T" of the requests, for messages.
  std::string where() const;
  const std::string& client_prefix() const { return client_prefix_; }

 private:
  friend class RouterPolicy;
  struct Mailbox {
    std::mutex mu;
    std::condition_variable cv;
    std::deque<transport::ActionReply> replies;
  };
  std::string attach(std::shared_ptr<Mailbox> mailbox);  // returns the new client id
  void detach(const std::string& client_id, const RouterStats& stats);
  void send(const transport::ActionRequest& request);
  void on_reply(const transport::ActionReply& reply);

  std::shared_ptr<transport::Participant> participant_;
  std::string client_prefix_;
  transport::Writer<transport::ActionRequest> requests_;
  transport::Writer<transport::EpisodeResult> results_;
  transport::Reader<transport::ActionReply> replies_;  // last: its callback uses the above
  mutable std::mutex mu_;
  std::map<std::string, std::shared_ptr<Mailbox>> mailboxes_;
  uint64_t next_client_ = 0;
  uint64_t foreign_ = 0;
  bool router_seen_ = false;
  bool published_ = false;
  RouterStats stats_;
};

// One client of the router. Not thread-safe: one RouterPolicy per environment / thread (they
// share the RouterLink).
class RouterPolicy : public Policy {
 public:
  RouterPolicy(std::shared_ptr<RouterLink> link, RouterPolicyOptions options);
  ~RouterPolicy() override;  // hands its statistics to the link
  RouterPolicy(const RouterPolicy&) = delete;
  RouterPolicy& operator=(const RouterPolicy&) = delete;

  std::string name() const override { return "router"; }
  int n_obs_steps() const override { return options_.n_obs_steps; }
  void reset(const Task& task, uint64_t seed) override;
  std::vector<Action> act(const std::vector<const Observation*>& history) override;
  int act_ahead() const override { return options_.act_ahead; }
  void begin_act(const std::vector<const Observation*>& history) override;
  std::vector<Action> finish_act(int executed) override;

  const std::string& client_id() const { return client_id_; }
  const RouterStats& stats() const { return stats_; }
  // Seed of the request_index-th act() call (0-based) of the episode with `episode_seed`.
  static uint64_t request_seed(uint64_t episode_seed, uint64_t request_index);

 private:
  // A request begun and not yet answered: its attempts share the observation and the seed.
  struct Pending {
    transport::ActionRequest request;
    uint64_t first_id = 0;
    std::vector<std::chrono::steady_clock::time_point> sent_at;  // index: id - first_id
    std::chrono::steady_clock::time_point started;
  };
  transport::ActionRequest make_request(const std::vector<const Observation*>& history);
  void send_attempt(Pending& p);
  // The reply's rows to execute, after skipping the first `skip` (acting ahead).
  std::vector<Action> execute_rows(const transport::ActionReply& reply, int skip) const;

  std::shared_ptr<RouterLink> link_;
  RouterPolicyOptions options_;
  std::shared_ptr<RouterLink::Mailbox> mailbox_;
  std::string client_id_;
  uint64_t next_request_id_ = 1;
  uint64_t episode_seed_ = 0;
  uint64_t episode_requests_ = 0;
  std::optional<Pending> pending_;
  RouterStats stats_;
};

}  // namespace fdp::sim::remote
