// A ScoreRequest as a hostile router could send it to an actor: any dims, counts, values,
// timesteps (one or one per row), targets and router ids, through ScoreServer::handle (the actor's
// computation, no DDS). A request for this component always gets one reply: kOk with eps of the
// request's shape, all finite, or an error status with its reason.
#include <cmath>

#include "actor/score_server.h"
#include "policy/components/component_stack.h"
#include "policy/config.h"
#include "policy/single_component.h"
#include "tests/fuzz/fuzz_target.h"

namespace {

fdp::actor::ScoreServer& server() {
  static fdp::actor::ScoreServer s([] {
    fdp::policy::SingleComponent c;
    c.index = 1;
    c.policy = fdp::policy::default_low_dim_config(3, 2, 2);
    for (auto& comp : *c.policy.mutable_components()) comp.mutable_mlp()->set_width(8);
    c.shape = fdp::policy::component_shape(c.policy);
    c.architecture_hash = fdp::policy::architecture_hash(c.policy.components(1), c.shape);
    c.train_steps = c.policy.scheduler().train_steps();
    c.stack = fdp::policy::make_component_stack(c.policy.components(1), c.shape, 1);
    return c;
  }());
  return s;
}

void check(bool ok, const char* what) { fdp::fuzz::require(ok, "score_request", what); }

// Mostly the dims a router would send, sometimes anything.
uint32_t dim(fdp::fuzz::Bytes& in, uint32_t usual) {
  const uint8_t pick = in.byte() % 8;
  if (pick < 5) return usual;
  if (pick < 7) return in.byte() % 5;
  return static_cast<uint32_t>(in.wide(4));
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  fdp::fuzz::Bytes in{data, size};
  auto& s = server();
  const auto& shape = s.component().shape;
  fdp::transport::ScoreRequest r;
  r.router_id = in.text(12);
  r.request_id = in.byte();
  r.step_index = in.byte();
  r.timestep = in.byte() % 4 == 0 ? static_cast<uint32_t>(in.wide(4)) : in.byte();
  const uint32_t batch = 1 + in.byte() % 3;
  for (int i = in.byte() % 5; i > 0; --i) {
    const uint32_t usual = r.action_dims.empty()       ? batch
                           : r.action_dims.size() == 1 ? uint32_t(shape.horizon)
                                                       : uint32_t(shape.action_dim);
    r.action_dims.push_back(dim(in, usual));
  }
  for (int i = in.byte() % 4; i > 0; --i) {
    const uint32_t usual = r.conditioning_dims.empty() ? batch : uint32_t(shape.cond_dim);
    r.conditioning_dims.push_back(dim(in, usual));
  }
  // Values: the count the dims ask for, give or take, each a raw float or a small one.
  auto fill = [&](std::vector<float>& v, size_t want) {
    const uint8_t pick = in.byte() % 8;
    const size_t n = pick < 6 ? want : pick == 6 ? want + 1 - 2 * (want > 0) : in.byte();
    for (size_t i = 0; i < n && i < 4096; ++i)
      v.push_back(in.byte() % 16 == 0 ? in.value() : (in.byte() - 128) / 64.f);
  };
  fill(r.noisy_actions, size_t{batch} * shape.horizon * shape.action_dim);
  fill(r.conditioning, size_t{batch} * shape.cond_dim);
  for (int i = in.byte() % 3; i > 0; --i) r.target_components.push_back(in.byte() % 3);
  // A timestep per row, as a router whose batch holds requests at different steps sends them:
  // usually none or one per row, sometimes any count, sometimes any value.
  if (const uint8_t per_row = in.byte() % 4; per_row > 0) {
    const size_t n = per_row == 3 ? in.byte() % 6 : batch;
    for (size_t i = 0; i < n; ++i)
      r.timesteps.push_back(in.byte() % 8 == 0 ? static_cast<uint32_t>(in.wide(4)) : in.byte());
  }

  const auto reply = s.handle(r);
  const bool for_me = r.target_components.empty() ||
                      std::find(r.target_components.begin(), r.target_components.end(), 1u) !=
                          r.target_components.end();
  check(reply.has_value() == for_me,
        "a request for this component went unanswered (or the reverse)");
  if (!reply) return 0;
  check(reply->request_id == r.request_id && reply->step_index == r.step_index,
        "reply does not name its request");
  if (reply->status == fdp::transport::Status::kOk) {
    check(reply->eps_dims == r.action_dims, "eps dims differ from the request's");
    check(reply->eps.size() == r.noisy_actions.size(), "eps size differs from the request's");
    for (float e : reply->eps) check(std::isfinite(e), "a non-finite eps was sent");
  } else {
    check(!reply->error.empty(), "an error reply without its reason");
  }
  return 0;
}

namespace fdp::fuzz {
std::vector<std::string> seeds() {
  // A well-formed request (every dim "usual", the counts the dims need, no targets) and one
  // with a NaN in the conditioning.
  std::string ok = std::string("\x02rt\x05\x00\x10", 6) + '\x00' + '\x03' +
                   std::string("\x00\x00\x00", 3) + '\x02' + std::string("\x00\x00", 2) + '\x00';
  return {ok, ok + std::string(64, '\x10')};
}
}  // namespace fdp::fuzz
