#pragma once
// ScoreServer: the actor's computation, apart from DDS. Holds one component (immutable weights
// between parameter versions) and answers ScoreRequests: validates the request, evaluates
// eps_i(a^k, c, k) for the whole batch and fills a ScoreReply. A malformed request gets a reply
// with Status::kBadRequest and an error naming the offending values; it never throws.
#include <cstdint>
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

  // Swaps in new weights (a verified streamed version) between requests.
  void replace(std::shared_ptr<policy::ComponentStack> stack, uint64_t version);

  int64_t component_index() const { return component_.index; }
  uint64_t architecture_hash() const { return component_.architecture_hash; }
  uint64_t parameter_version() const;
  const policy::SingleComponent& component() const { return component_; }

 private:
  // The request's problem, or empty when it is well formed.
  std::string validate(const transport::ScoreRequest& request) const;

  policy::SingleComponent component_;
  mutable std::mutex mutex_;  // handle() may be called from several middleware threads
  // Per-request scratch (what depends on c alone), reused across the request's steps.
  std::string cache_router_;
  uint64_t cache_request_ = 0;
  std::vector<float> cache_cond_;
  std::unique_ptr<policy::RequestCache> cache_;
};

}  // namespace fdp::actor
