#pragma once
// fdp_actor's process logic: serves one component of a checkpoint over DDS.
//   - answers ScoreRequests that target its component (all, when the target list is empty) with
//     eps for the whole batch; malformed requests get an error reply, never a crash;
//   - announces itself (keyed by component index, transient-local): architecture hash,
//     parameter version, frozen flag, host, pid, state;
//   - obeys ControlCommands (freeze / unfreeze / status / shutdown) addressed to it;
//   - takes streamed parameter versions of its module (ParameterChunk): a complete, verified
//     version serves every request begun after it arrived, while a request in progress finishes
//     on the version it began with; a partial or corrupt one is discarded and the old one keeps
//     serving; a frozen actor ignores updates;
//   - with await_parameters, serves a component the checkpoint does not hold yet once the
//     learner streams its first version (new-component adaptation against a running graph);
//   - drain(): announces kDraining, finishes the requests it has started, refuses new ones,
//     then disposes its announcement.
#include <atomic>
#include <chrono>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <utility>

#include "actor/score_server.h"
#include "common/log_limit.h"
#include "common/stats.h"
#include "transport/parameter_stream.h"
#include "transport/participant.h"

namespace fdp::actor {

struct ActorOptions {
  std::string checkpoint;
  int64_t component = 0;
  // A component the checkpoint does not hold (index >= K) with the architecture of
  // `source`: announced as starting until the learner streams its first version, then serving.
  bool await_parameters = false;
  int64_t source = 0;
  std::chrono::milliseconds drain_timeout{2000};  // longest wait for started requests
  std::chrono::milliseconds drain_idle{150};      // drained once no started request for this long
  // Ed25519 public key (PEM) of the learner: only streamed versions it signed are taken.
  // Empty: unsigned versions are taken too.
  std::string learner_key;
};

class Actor {
 public:
  // Loads the component (only its module) and starts serving on `participant`.
  Actor(const ActorOptions& options, std::shared_ptr<transport::Participant> participant);
  ~Actor();
  Actor(const Actor&) = delete;
  Actor& operator=(const Actor&) = delete;

  const std::string& id() const { return id_; }
  int64_t component_index() const { return server_.component_index(); }
  // A ControlCommand asked this actor to shut down.
  bool shutdown_requested() const { return shutdown_requested_; }

  void publish_statistics();
  // Publishes the announcement again, unchanged (called with the statistics). A router that lost
  // this actor's liveliness (the process paused, or its link cut, for longer than the lease)
  // holds the announcement as not alive until a new sample arrives: Cyclone DDS does not revive
  // it when the writer is heard again, so without this a stopped-then-continued actor was never
  // used again.
  void reannounce();
  void drain();

 private:
  void on_request(const transport::ScoreRequest& request);
  // An kUnavailable reply to `request`.
  transport::ScoreReply refusal(const transport::ScoreRequest& request, std::string why) const;
  void on_control(const transport::ControlCommand& command);
  void announce(transport::ComponentState state);
  void on_chunk(const transport::ParameterChunk& chunk);

  ActorOptions options_;
  std::string id_;
  ScoreServer server_;
  std::shared_ptr<transport::Participant> participant_;
  transport::Writer<transport::ScoreReply> replies_;
  transport::Writer<transport::ComponentAnnouncement> announcements_;
  transport::Writer<transport::Statistics> statistics_;
  transport::Reader<transport::ScoreRequest> requests_;
  transport::Reader<transport::ControlCommand> control_;
  transport::Reader<transport::ParameterChunk> parameters_;

  std::atomic<bool> frozen_{false};
  std::atomic<bool> draining_{false};
  std::atomic<bool> shutdown_requested_{false};
  std::atomic<bool> awaiting_{false};  // no streamed version yet (await_parameters)
  std::mutex stats_mutex_;             // guards what follows
  transport::ComponentState state_ = transport::ComponentState::kStarting;
  // Each router's current request (a router runs one batch at a time): the one a drain lets
  // finish. At most ScoreServer::kMaxPins routers, least recently started dropped first.
  struct Started {
    uint64_t request_id = 0;
    std::chrono::steady_clock::time_point at;
  };
  std::map<std::string, Started> started_;
  std::chrono::steady_clock::time_point last_request_;
  uint64_t served_ = 0, bad_requests_ = 0, refused_ = 0, pings_ = 0;
  uint64_t expired_ = 0;  // steps that arrived past their deadline, not computed
  RecentSamples compute_us_;
  // Parameter streaming (under stats_mutex_).
  transport::ChunkAssembler assembler_;
  uint64_t updates_applied_ = 0, updates_rejected_ = 0, updates_ignored_frozen_ = 0;
  std::atomic<uint64_t> control_refused_{0};  // commands that named no target
  std::atomic<long> inject_delay_ms_{0};      // fault injection (kCustom "inject-delay-ms=N")
  // Warnings peers can trigger at will: bad requests and commands; streamed versions refused.
  log::Limit request_log_, stream_log_;
};

}  // namespace fdp::actor
