// ScoreReplies as any participant on the domain could publish them while a router's step is in
// flight: any router id, batch, step, component, version, status, dims, counts and values,
// through check_reply (the router's own decision, no DDS), several replies a step, with the
// router's bookkeeping between them as RemoteScoreFunction keeps it. Invariants: a reply is
// accepted only if it is this step's, from a component asked and still in the batch, the first
// from it this step, kOk, of the step's shape, finite and of the batch's version; and once a
// component is dropped nothing of it is accepted again.
#include <algorithm>
#include <cmath>

#include "router_service/reply_check.h"
#include "tests/fuzz/fuzz_target.h"

namespace {

namespace tp = fdp::transport;
using fdp::router::ReplyVerdict;

void check(bool ok, const char* what) { fdp::fuzz::require(ok, "score_reply", what); }

// Mostly the value the router expects, sometimes another small one, sometimes anything.
uint64_t near(fdp::fuzz::Bytes& in, uint64_t usual, int wide_bytes) {
  const uint8_t pick = in.byte() % 8;
  if (pick < 5) return usual;
  if (pick < 7) return in.byte() % 4;
  return in.wide(wide_bytes);
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  fdp::fuzz::Bytes in{data, size};
  fdp::router::StepInFlight step;
  step.router_id = "router-" + std::to_string(in.byte() % 2);
  step.batch_id = 1 + in.byte() % 3;
  step.step = in.byte() % 3;
  step.dims = {1u + in.byte() % 3, 1u + in.byte() % 4, 1u + in.byte() % 3};
  step.numel = size_t{step.dims[0]} * step.dims[1] * step.dims[2];
  for (int64_t c = 0; c < 6; ++c) {
    const uint8_t role = in.byte() % 4;  // asked, probed, dropped earlier, or not in the batch
    if (role == 0) step.awaited.insert(c);
    if (role == 1) step.probes.insert(c);
    if (role == 2) step.dropped.insert(c);
    if (role == 0 && in.byte() % 2) step.announced[c] = in.byte() % 3;
    if (role == 0 && in.byte() % 4 == 0) step.versions[c] = in.byte() % 3;
  }
  const auto asked = step.awaited;
  for (int n = 1 + in.byte() % 12; n > 0 && in.n > 0; --n) {
    tp::ScoreReply r;
    r.router_id = in.byte() % 6 ? step.router_id : in.text(10);
    r.request_id = near(in, step.batch_id, 8);
    r.step_index = static_cast<uint32_t>(near(in, step.step, 4));
    r.component_index = static_cast<uint32_t>(in.byte() % 4 ? in.byte() % 8 : in.wide(4));
    r.parameter_version = near(in, in.byte() % 3, 8);
    r.status = in.byte() % 8 ? tp::Status::kOk : static_cast<tp::Status>(in.wide(4));
    if (in.byte() % 6) {
      r.eps_dims = step.dims;
    } else {
      for (int i = in.byte() % 5; i > 0; --i)
        r.eps_dims.push_back(static_cast<uint32_t>(in.wide(4)));
    }
    const uint8_t count = in.byte() % 8;
    const size_t want = count < 6 ? step.numel : count == 6 ? step.numel + 1 : in.byte();
    for (size_t i = 0; i < want && i < 4096; ++i)
      r.eps.push_back(in.byte() % 32 == 0 ? in.value() : (in.byte() - 128) / 64.f);

    const auto verdict = fdp::router::check_reply(r, step);
    const int64_t c = r.component_index;
    if (verdict == ReplyVerdict::kAccepted) {
      check(r.router_id == step.router_id, "another router's reply was accepted");
      check(r.request_id == step.batch_id && r.request_id != tp::kPingRequestId &&
                r.step_index == step.step,
            "a reply to another batch or step was accepted");
      check(asked.count(c) && step.awaited.count(c), "a component not asked was accepted");
      check(!step.dropped.count(c), "a dropped component was accepted");
      check(!step.answered.count(c), "a second reply from one component was accepted");
      check(r.status == tp::Status::kOk, "an error reply was accepted");
      check(r.eps.size() == step.numel && r.eps_dims == step.dims,
            "a reply of the wrong shape was accepted");
      check(std::all_of(r.eps.begin(), r.eps.end(), [](float v) { return std::isfinite(v); }),
            "a non-finite eps was accepted");
      const auto a = step.announced.find(c);
      check(a == step.announced.end() || r.parameter_version >= a->second,
            "a version older than announced was accepted");
      const auto v = step.versions.find(c);
      check(v == step.versions.end() || v->second == r.parameter_version,
            "a second parameter version within one batch was accepted");
      step.answered.insert(c);
      step.versions[c] = r.parameter_version;
    } else if (verdict == ReplyVerdict::kErrorStatus) {
      check(r.status != tp::Status::kOk, "an ok reply was called an error");
      step.awaited.erase(c);  // the router drops the component for the batch
      step.dropped.insert(c);
      step.versions.erase(c);
    }
    check(fdp::router::to_string(verdict)[0] != '?', "a verdict without a name");
  }
  return 0;
}

namespace fdp::fuzz {
std::vector<std::string> seeds() {
  // A step of batch 1, step 0, dims 1 x 1 x 1, awaiting components 0..5 (no versions on
  // record); then valid replies ("usual" everywhere, one eps value of 0.0) from the components
  // named, a duplicate included in the second seed.
  std::string step(6, '\x00');
  for (int c = 0; c < 6; ++c) step += std::string("\x00\x00\x01", 3);
  auto reply = [](char component) {
    return std::string("\x01\x00\x00\x01", 4) + component +
           std::string("\x00\x00\x01\x01\x00\x01\x80", 7);
  };
  return {step + '\x00' + reply('\x00'),
          step + '\x03' + reply('\x00') + reply('\x01') + reply('\x01') + reply('\x05')};
}
}  // namespace fdp::fuzz
