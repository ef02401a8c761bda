#pragma once
// ScoreServer: the actor's computation, apart from DDS. Holds one component (immutable weights
// between parameter versions) and answers ScoreRequests: validates the request, evaluates
// eps_i(a^k, c, k) for the whole batch and fills a ScoreReply. A malformed request gets a reply
// with Status::kBadRequest and an error naming the offending values; it never throws.
//
// Versions are pinned per request: a router's request (its batch in flight, which requests
// join and leave at step boundaries) is answered, at every one of its steps, by the weights
// that were current when its first step arrived, however late in the request a new version is
// swapped in (a router refuses a batch whose replies change version; it starts a new one when a
// version is announced). A router runs one request at a time, each row at its own timestep, so
// a pin lives until that router's next request; pins of routers
// gone quiet are released after a while and there are at most kMaxPins (the router id comes
// from the network).
#include <chrono>
#include <cstdint>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include "policy/single_component.h"
#include "transport/messages.h"

namespace fdp::actor {

class ScoreServer {
 public:
  explicit ScoreServer(policy::SingleComponent component);

  // nullopt when the request targets other components only (not for us).
  std::optional<transport::ScoreReply> handle(const transport::ScoreRequest& request);

  // Makes new weights (a verified streamed version) current: requests begun from now on use
  // them; requests in progress finish on the version they began with.
  void replace(std::shared_ptr<policy::ComponentStack> stack, uint64_t version);

  int64_t component_index() const { return component_.index; }
  uint64_t architecture_hash() const { return component_.architecture_hash; }
  // The current version: the one a request beginning now is answered with.
  uint64_t parameter_version() const;
  const policy::SingleComponent& component() const { return component_; }
  // Routers whose request in progress holds a pin (for statistics and tests).
  size_t pinned_requests() const;

  static constexpr size_t kMaxPins = 256;
  // A step that arrives this long after its deadline (ScoreRequest::deadline_ns) is not
  // computed: the router has moved on (a stopped or starved actor wakes up to a queue of them).
  // The slack absorbs clock offsets between hosts.
  static constexpr std::chrono::milliseconds kExpirySlack{500};
  // A pin nobody used for this long belongs to a router that went away.
  static constexpr std::chrono::seconds kPinIdle{60};

 private:
  // One router's request in progress: its weights and its scratch (what depends on c alone,
  // reused across the request's steps).
  struct Pin {
    uint64_t request_id = 0;
    std::shared_ptr<policy::ComponentStack> stack;
    uint64_t version = 0;
    std::vector<float> cond;
    std::unique_ptr<policy::RequestCache> cache;
    std::chrono::steady_clock::time_point used;
  };
  // The request's problem, or empty when it is well formed.
  std::string validate(const transport::ScoreRequest& request) const;
  // The pin of `request` (a new one, on the current weights, for a request not seen before).
  Pin& pin_for(const transport::ScoreRequest& request);  // requires mutex_

  policy::SingleComponent component_;  // stack and parameter_version: the current version
  mutable std::mutex mutex_;           // handle() may be called from several middleware threads
  std::map<std::string, Pin> pins_;    // by router id
};

}  // namespace fdp::actor
