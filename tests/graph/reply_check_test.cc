// check_reply in process: which score replies a router's step accepts, one rule at a time.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "router_service/reply_check.h"

namespace fdp::router {
namespace {

StepInFlight step() {
  StepInFlight s;
  s.router_id = "router-a";
  s.batch_id = 7;
  s.step = 2;
  s.dims = {1, 2, 3};
  s.numel = 6;
  s.awaited = {0, 1, 2};
  s.probes = {3};
  s.dropped = {4};
  s.announced = {{0, 5}, {1, 0}, {2, 0}};
  return s;
}

transport::ScoreReply reply(uint32_t component) {
  transport::ScoreReply r;
  r.router_id = "router-a";
  r.request_id = 7;
  r.step_index = 2;
  r.component_index = component;
  r.parameter_version = 5;
  r.eps.assign(6, 0.25f);
  r.eps_dims = {1, 2, 3};
  return r;
}

TEST(ReplyCheck, AValidReplyToTheStepIsAccepted) {
  EXPECT_EQ(check_reply(reply(0), step()), ReplyVerdict::kAccepted);
  EXPECT_EQ(check_reply(reply(1), step()), ReplyVerdict::kAccepted);
}

TEST(ReplyCheck, TrafficForOthersAndForEarlierStepsIsNotComposed) {
  auto r = reply(0);
  r.router_id = "router-b";
  EXPECT_EQ(check_reply(r, step()), ReplyVerdict::kOtherRouter);
  r = reply(0);
  r.request_id = transport::kPingRequestId;
  EXPECT_EQ(check_reply(r, step()), ReplyVerdict::kPing);
  EXPECT_EQ(check_reply(reply(3), step()), ReplyVerdict::kProbe);
  r = reply(0);
  r.step_index = 1;
  EXPECT_EQ(check_reply(r, step()), ReplyVerdict::kLate);
  r = reply(0);
  r.request_id = 6;
  EXPECT_EQ(check_reply(r, step()), ReplyVerdict::kLate);
  EXPECT_EQ(check_reply(reply(4), step()), ReplyVerdict::kLate);  // dropped earlier
  EXPECT_EQ(check_reply(reply(9), step()), ReplyVerdict::kUnknownComponent);
  auto s = step();
  s.answered = {1};
  EXPECT_EQ(check_reply(reply(1), s), ReplyVerdict::kDuplicate);
}

TEST(ReplyCheck, ABadPayloadIsNamed) {
  auto r = reply(0);
  r.status = transport::Status::kBadRequest;
  EXPECT_EQ(check_reply(r, step()), ReplyVerdict::kErrorStatus);
  r = reply(0);
  r.eps.pop_back();
  EXPECT_EQ(check_reply(r, step()), ReplyVerdict::kWrongShape);
  r = reply(0);
  r.eps_dims = {1, 3, 2};  // the right count in another shape
  EXPECT_EQ(check_reply(r, step()), ReplyVerdict::kWrongShape);
  r = reply(0);
  r.eps[4] = std::numeric_limits<float>::quiet_NaN();
  EXPECT_EQ(check_reply(r, step()), ReplyVerdict::kNonFinite);
  r.eps[4] = std::numeric_limits<float>::infinity();
  EXPECT_EQ(check_reply(r, step()), ReplyVerdict::kNonFinite);
}

TEST(ReplyCheck, VersionsOlderThanAnnouncedOrChangingWithinABatchAreStale) {
  auto r = reply(0);
  r.parameter_version = 4;  // announced 5 when the batch began
  EXPECT_EQ(check_reply(r, step()), ReplyVerdict::kStaleVersion);
  r.parameter_version = 6;  // newer than announced: weights swapped in since, accepted
  EXPECT_EQ(check_reply(r, step()), ReplyVerdict::kAccepted);
  auto s = step();
  s.versions = {{0, 6}};  // answered earlier steps of this batch on version 6
  r.parameter_version = 7;
  EXPECT_EQ(check_reply(r, s), ReplyVerdict::kStaleVersion);
  r.parameter_version = 6;
  EXPECT_EQ(check_reply(r, s), ReplyVerdict::kAccepted);
}

TEST(ReplyCheck, EveryVerdictHasAName) {
  for (auto v : {ReplyVerdict::kAccepted, ReplyVerdict::kOtherRouter, ReplyVerdict::kPing,
                 ReplyVerdict::kProbe, ReplyVerdict::kLate, ReplyVerdict::kUnknownComponent,
                 ReplyVerdict::kDuplicate, ReplyVerdict::kErrorStatus, ReplyVerdict::kWrongShape,
                 ReplyVerdict::kNonFinite, ReplyVerdict::kStaleVersion}) {
    EXPECT_STRNE(to_string(v), "?");
  }
}

}  // namespace
}  // namespace fdp::router
