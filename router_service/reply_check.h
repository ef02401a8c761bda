#pragma once
// What the router makes of one ScoreReply while a batch's step is in flight. Any participant on
// the domain can publish replies, so every one passes this decision before its eps can reach the
// composition. Kept apart from the DDS plumbing (RemoteScoreFunction acts on the verdict) so a
// fuzzer drives the very rules the router applies (tests/fuzz/score_reply_fuzz.cc).
#include <cstddef>
#include <cstdint>
#include <map>
#include <set>
#include <string>
#include <vector>

#include "transport/messages.h"

namespace fdp::router {

enum class ReplyVerdict {
  kAccepted,          // valid eps for the step: compose it
  kOtherRouter,       // another router's traffic: ignore
  kPing,              // a readiness-ping reply
  kProbe,             // from a quarantined component asked this batch (checked by the prober)
  kLate,              // for an earlier step or batch, or from a component dropped this batch
  kUnknownComponent,  // from a component this batch did not ask
  kDuplicate,         // a second reply from a component that already answered this step
  kErrorStatus,       // the actor reported an error: the component is dropped for the batch
  kWrongShape,        // eps count or dims differ from the step's noisy actions
  kNonFinite,         // NaN or Inf in eps
  kStaleVersion,      // from weights older than announced, or not this batch's version
};
const char* to_string(ReplyVerdict v);

// The step a reply is checked against: what the router asked, and of whom.
struct StepInFlight {
  std::string router_id;
  uint64_t batch_id = 0;
  uint32_t step = 0;
  std::vector<uint32_t> dims;             // of the step's noisy actions
  size_t numel = 0;                       // their product
  std::set<int64_t> awaited;              // asked and still in the batch
  std::set<int64_t> probes;               // quarantined, asked without being waited for
  std::set<int64_t> dropped;              // left out earlier in this batch
  std::set<int64_t> answered;             // already gave a valid reply to this step
  std::map<int64_t, uint64_t> announced;  // version each component announced at batch start
  std::map<int64_t, uint64_t> versions;   // version each component answered with this batch
};

ReplyVerdict check_reply(const transport::ScoreReply& r, const StepInFlight& step);

// The payload's own checks (status, shape, finiteness), shared with probe replies:
// kAccepted, kErrorStatus, kWrongShape or kNonFinite.
ReplyVerdict check_payload(const transport::ScoreReply& r, size_t numel,
                           const std::vector<uint32_t>& dims);

}  // namespace fdp::router
