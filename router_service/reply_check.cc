#include "router_service/reply_check.h"

#include <algorithm>
#include <cmath>

namespace fdp::router {

const char* to_string(ReplyVerdict v) {
  switch (v) {
    case ReplyVerdict::kAccepted:
      return "accepted";
    case ReplyVerdict::kOtherRouter:
      return "other router";
    case ReplyVerdict::kPing:
      return "ping";
    case ReplyVerdict::kProbe:
      return "probe";
    case ReplyVerdict::kLate:
      return "late";
    case ReplyVerdict::kUnknownComponent:
      return "unknown component";
    case ReplyVerdict::kDuplicate:
      return "duplicate";
    case ReplyVerdict::kErrorStatus:
      return "error status";
    case ReplyVerdict::kWrongShape:
      return "wrong shape";
    case ReplyVerdict::kNonFinite:
      return "non-finite";
    case ReplyVerdict::kStaleVersion:
      return "stale version";
  }
  return "?";
}

ReplyVerdict check_payload(const transport::ScoreReply& r, size_t numel,
                           const std::vector<uint32_t>& dims) {
  if (r.status != transport::Status::kOk) return ReplyVerdict::kErrorStatus;
  if (r.eps.size() != numel || r.eps_dims != dims) return ReplyVerdict::kWrongShape;
  if (!std::all_of(r.eps.begin(), r.eps.end(), [](float v) { return std::isfinite(v); })) {
    return ReplyVerdict::kNonFinite;
  }
  return ReplyVerdict::kAccepted;
}

ReplyVerdict check_reply(const transport::ScoreReply& r, const StepInFlight& step) {
  if (r.router_id != step.router_id) return ReplyVerdict::kOtherRouter;
  if (r.request_id == transport::kPingRequestId) return ReplyVerdict::kPing;
  const int64_t c = r.component_index;
  if (step.probes.count(c) && r.request_id == step.batch_id) return ReplyVerdict::kProbe;
  if (r.request_id != step.batch_id || r.step_index != step.step) return ReplyVerdict::kLate;
  if (!step.awaited.count(c)) {
    return step.dropped.count(c) ? ReplyVerdict::kLate : ReplyVerdict::kUnknownComponent;
  }
  if (step.answered.count(c)) return ReplyVerdict::kDuplicate;
  if (auto v = check_payload(r, step.numel, step.dims); v != ReplyVerdict::kAccepted) return v;
  const auto announced = step.announced.find(c);
  const auto known = step.versions.find(c);
  if ((announced != step.announced.end() && r.parameter_version < announced->second) ||
      (known != step.versions.end() && known->second != r.parameter_version)) {
    return ReplyVerdict::kStaleVersion;
  }
  return ReplyVerdict::kAccepted;
}

}  // namespace fdp::router
