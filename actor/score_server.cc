#include "actor/score_server.h"

#include <torch/torch.h>

#include <algorithm>
#include <chrono>
#include <cmath>

#include "common/bounded.h"
#include "common/error.h"

namespace fdp::actor {
namespace tp = fdp::transport;

ScoreServer::ScoreServer(policy::SingleComponent component) : component_(std::move(component)) {}

uint64_t ScoreServer::parameter_version() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return component_.parameter_version;
}

void ScoreServer::replace(std::shared_ptr<policy::ComponentStack> stack, uint64_t version) {
  std::lock_guard<std::mutex> lock(mutex_);
  component_.stack = std::move(stack);  // pins keep the old weights alive while they need them
  component_.parameter_version = version;
}

size_t ScoreServer::pinned_requests() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return pins_.size();
}

ScoreServer::Pin& ScoreServer::pin_for(const tp::ScoreRequest& r) {
  const auto now = std::chrono::steady_clock::now();
  auto it = pins_.find(r.router_id);
  if (it != pins_.end() && it->second.request_id == r.request_id) {
    it->second.used = now;
    return it->second;
  }
  if (it == pins_.end()) {
    // Release pins of routers gone quiet, then the least recently used one if still full.
    for (auto p = pins_.begin(); p != pins_.end();) {
      p = now - p->second.used > kPinIdle ? pins_.erase(p) : std::next(p);
    }
    bounded::make_room(pins_, kMaxPins, [](const Pin& p) { return p.used; });
    it = pins_.emplace(r.router_id, Pin{}).first;
  }
  // This router's next request: it begins on the current weights.
  Pin& p = it->second;
  p.request_id = r.request_id;
  p.stack = component_.stack;
  p.version = component_.parameter_version;
  p.cond.clear();
  p.cache.reset();
  p.used = now;
  return p;
}

std::string ScoreServer::validate(const tp::ScoreRequest& r) const {
  if (auto why = tp::id_problem("router_id", r.router_id); !why.empty()) return why;
  const auto& s = component_.shape;
  if (r.action_dims.size() != 3 || r.action_dims[0] == 0 || r.action_dims[1] != s.horizon ||
      r.action_dims[2] != s.action_dim) {
    return fmt::format("action_dims [{}]: expected [batch, {}, {}]", fmt::join(r.action_dims, ","),
                       s.horizon, s.action_dim);
  }
  const uint64_t batch = r.action_dims[0];
  if (r.noisy_actions.size() != batch * s.horizon * s.action_dim) {
    return fmt::format("noisy_actions has {} values, action_dims [{}] needs {}",
                       r.noisy_actions.size(), fmt::join(r.action_dims, ","),
                       batch * s.horizon * s.action_dim);
  }
  if (r.conditioning_dims.size() != 2 || r.conditioning_dims[0] != batch ||
      r.conditioning_dims[1] != s.cond_dim) {
    return fmt::format("conditioning_dims [{}]: expected [{}, {}]",
                       fmt::join(r.conditioning_dims, ","), batch, s.cond_dim);
  }
  if (r.conditioning.size() != batch * s.cond_dim) {
    return fmt::format("conditioning has {} values, expected {}", r.conditioning.size(),
                       batch * s.cond_dim);
  }
  if (r.timestep >= component_.train_steps) {
    return fmt::format("timestep {} outside the schedule's [0, {})", r.timestep,
                       component_.train_steps);
  }
  if (!r.timesteps.empty() && r.timesteps.size() != batch) {
    return fmt::format("{} timesteps for a batch of {} rows (expected one per row, or none)",
                       r.timesteps.size(), batch);
  }
  for (size_t i = 0; i < r.timesteps.size(); ++i) {
    if (r.timesteps[i] >= component_.train_steps) {
      return fmt::format("timesteps[{}] = {} outside the schedule's [0, {})", i, r.timesteps[i],
                         component_.train_steps);
    }
  }
  auto finite = [](const std::vector<float>& v) {
    return std::all_of(v.begin(), v.end(), [](float x) { return std::isfinite(x); });
  };
  if (!finite(r.noisy_actions)) return "noisy_actions contains NaN or Inf";
  if (!finite(r.conditioning)) return "conditioning contains NaN or Inf";
  return "";
}

std::optional<tp::ScoreReply> ScoreServer::handle(const tp::ScoreRequest& r) {
  const uint32_t me = static_cast<uint32_t>(component_.index);
  if (!r.target_components.empty() &&
      std::find(r.target_components.begin(), r.target_components.end(), me) ==
          r.target_components.end()) {
    return std::nullopt;
  }
  const auto start = std::chrono::steady_clock::now();
  tp::ScoreReply reply;
  reply.router_id = r.router_id;
  reply.request_id = r.request_id;
  reply.step_index = r.step_index;
  reply.component_index = me;
  if (tp::is_readiness_ping(r)) {
    std::lock_guard<std::mutex> lock(mutex_);
    reply.parameter_version = component_.parameter_version;
    return reply;
  }
  if (r.deadline_ns != 0) {
    const auto now = std::chrono::duration_cast<std::chrono::nanoseconds>(
                         std::chrono::system_clock::now().time_since_epoch())
                         .count();
    const auto slack = std::chrono::nanoseconds(kExpirySlack).count();
    if (now > 0 && static_cast<uint64_t>(now) > r.deadline_ns + static_cast<uint64_t>(slack)) {
      reply.status = tp::Status::kDeadlineExceeded;
      reply.error = fmt::format(
          "component {}: request {} step {} arrived {} ms after its deadline; "
          "not computed",
          me, r.request_id, r.step_index, (static_cast<uint64_t>(now) - r.deadline_ns) / 1000000);
      std::lock_guard<std::mutex> lock(mutex_);
      reply.parameter_version = component_.parameter_version;
      return reply;
    }
  }

  std::lock_guard<std::mutex> lock(mutex_);
  if (auto problem = validate(r); !problem.empty()) {
    reply.parameter_version = component_.parameter_version;
    reply.status = tp::Status::kBadRequest;
    reply.error = fmt::format("component {}: request {} step {}: {}", me, r.request_id,
                              r.step_index, problem);
    return reply;
  }
  Pin& pin = pin_for(r);
  reply.parameter_version = pin.version;
  try {
    torch::NoGradGuard no_grad;
    const int64_t b = r.action_dims[0];
    const auto& s = component_.shape;
    // from_blob views the request's memory: no copy, and the request outlives the call.
    auto x = torch::from_blob(const_cast<float*>(r.noisy_actions.data()),
                              {b, s.horizon, s.action_dim}, torch::kFloat32);
    auto cond = torch::from_blob(const_cast<float*>(r.conditioning.data()), {b, s.cond_dim},
                                 torch::kFloat32);
    // c changes only when requests join or leave the router's batch: prepare its cache again then.
    if (!pin.cache || pin.cond != r.conditioning) {
      pin.cond = r.conditioning;
      pin.cache.reset();
      pin.cache = pin.stack->prepare(cond.clone());
    }
    auto eps = r.timesteps.empty()
                   ? pin.stack->forward_prepared(x, r.timestep, cond, pin.cache.get())
                   : pin.stack->forward_prepared_rows(
                         x, std::vector<int64_t>(r.timesteps.begin(), r.timesteps.end()), cond,
                         pin.cache.get());
    eps = eps[0].contiguous();
    reply.eps.assign(eps.data_ptr<float>(), eps.data_ptr<float>() + eps.numel());
    reply.eps_dims = r.action_dims;
  } catch (const std::exception& e) {
    reply.status = tp::Status::kInternal;
    reply.error = fmt::format("component {}: request {} step {}: {}", me, r.request_id,
                              r.step_index, e.what());
    reply.eps.clear();
  }
  reply.compute_us = static_cast<uint32_t>(std::chrono::duration_cast<std::chrono::microseconds>(
                                               std::chrono::steady_clock::now() - start)
                                               .count());
  return reply;
}

}  // namespace fdp::actor
