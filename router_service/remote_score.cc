#include "router_service/remote_score.h"

#include <algorithm>

#include "common/error.h"
#include "common/log.h"
#include "common/log_limit.h"
#include "policy/diffusion/compose.h"

namespace fdp::router {
namespace tp = fdp::transport;
using Clock = std::chrono::steady_clock;
namespace {
auto logger() { return log::get("router"); }

void assign_values(std::vector<float>& to, const torch::Tensor& t) {
  auto c = t.to(torch::kFloat32).contiguous();
  to.assign(c.data_ptr<float>(), c.data_ptr<float>() + c.numel());
}
}  // namespace

void ReplyMailbox::push(const tp::ScoreReply& r) {
  // Before the lock: a flood of other routers' replies does not contend with the serving loop.
  if (r.router_id != router_id_) {
    ++for_other_routers_;
    return;
  }
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (items_.size() >= kMaxItems) {
      items_.pop_front();
      ++overflowed_;
    }
    items_.push_back({r, Clock::now()});
  }
  cv_.notify_one();
}

size_t ReplyMailbox::clear() {
  std::lock_guard<std::mutex> lock(mutex_);
  const size_t n = items_.size();
  items_.clear();
  return n;
}

size_t ReplyMailbox::size() {
  std::lock_guard<std::mutex> lock(mutex_);
  return items_.size();
}

uint64_t ReplyMailbox::overflowed() {
  std::lock_guard<std::mutex> lock(mutex_);
  return overflowed_;
}

void ReplyMailbox::wake() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    woken_ = true;
  }
  cv_.notify_one();
}

std::deque<ReplyMailbox::Item> ReplyMailbox::wait(Clock::time_point until) {
  std::unique_lock<std::mutex> lock(mutex_);
  cv_.wait_until(lock, until, [&] { return !items_.empty() || woken_; });
  woken_ = false;
  std::deque<Item> out;
  out.swap(items_);
  return out;
}

RemoteScoreFunction::RemoteScoreFunction(std::string router_id,
                                         tp::Writer<tp::ScoreRequest> requests,
                                         ReplyMailbox& mailbox, const ComponentRegistry& registry,
                                         std::chrono::milliseconds step_deadline, bool renormalise)
    : requests_(std::move(requests)),
      mailbox_(mailbox),
      registry_(registry),
      step_deadline_(step_deadline),
      renormalise_(renormalise) {
  flight_.router_id = std::move(router_id);
}

void RemoteScoreFunction::wait_until_ready(const std::vector<int64_t>& live,
                                           std::chrono::milliseconds timeout) {
  // Often enough that a lost ping costs little, seldom enough to be no load.
  constexpr auto kPingInterval = std::chrono::milliseconds(20);
  auto pending = [&] {
    std::vector<uint32_t> out;
    const auto now = Clock::now();
    for (auto c : live) {
      const auto who = registry_.serving(c);
      if (!who) continue;
      if (auto r = ready_.find(c); r != ready_.end() && r->second == who->actor_id) continue;
      auto& p = pinging_[c];
      if (p.actor_id != who->actor_id) p = Pinging{who->actor_id, now, false};
      if (now - p.since < timeout) {
        out.push_back(static_cast<uint32_t>(c));
      } else if (!p.gave_up) {
        p.gave_up = true;
        logger()->warn(
            "component {} ({}) has not answered readiness pings for {} ms; asked "
            "without them",
            c, p.actor_id, timeout.count());
      }
    }
    return out;
  };
  auto next_ping = Clock::now();
  for (auto targets = pending(); !targets.empty(); targets = pending()) {
    if (Clock::now() >= next_ping) {
      tp::ScoreRequest ping;
      ping.router_id = flight_.router_id;
      ping.request_id = tp::kPingRequestId;
      ping.target_components = targets;
      requests_.write(ping);
      next_ping = Clock::now() + kPingInterval;
    }
    // No batch is in progress: whatever else arrives is for batches that are over.
    for (auto& item : mailbox_.wait(next_ping)) ping_reply(item.reply);
  }
}

void RemoteScoreFunction::ping_reply(const tp::ScoreReply& r) {
  if (r.router_id != flight_.router_id || r.request_id != tp::kPingRequestId) return;
  const int64_t c = r.component_index;
  auto p = pinging_.find(c);
  const auto who = registry_.serving(c);
  if (!who || p == pinging_.end() || p->second.actor_id != who->actor_id) return;
  ready_[c] = who->actor_id;
  logger()->info(
      "component {} ready ({} answered a readiness ping after {} ms)", c, who->actor_id,
      std::chrono::duration_cast<std::chrono::milliseconds>(Clock::now() - p->second.since)
          .count());
  pinging_.erase(p);
}

void RemoteScoreFunction::begin(uint64_t batch_id, const std::vector<int64_t>& components,
                                Clock::time_point deadline, const std::vector<int64_t>& live) {
  flight_.batch_id = batch_id;
  flight_.step = 0;
  // Nothing held now answers this batch (its first request is not sent yet): replies to
  // earlier batches, or traffic received while idle.
  mailbox_.clear();
  deadline_ = deadline;
  flight_.awaited = std::set<int64_t>(components.begin(), components.end());
  flight_.probes.clear();
  for (auto c : live) {
    if (quarantined_.count(c) && !flight_.awaited.count(c)) flight_.probes.insert(c);
  }
  step_sent_.clear();
  flight_.versions.clear();
  flight_.announced.clear();
  for (auto c : live) flight_.announced[c] = registry_.announced_version(c);
  for (auto c : components) flight_.announced[c] = registry_.announced_version(c);
  flight_.dropped.clear();
  lost_rows_.clear();
  events_.clear();
}

void RemoteScoreFunction::extend(const std::vector<int64_t>& components,
                                 Clock::time_point deadline) {
  deadline_ = std::max(deadline_, deadline);
  for (auto c : components) {
    if (flight_.dropped.count(c) || !flight_.awaited.insert(c).second) continue;
    flight_.probes.erase(c);
    // The batch's version: announced at its start (a newer one announced since is not the one
    // the actor pinned for this batch).
    flight_.announced.emplace(c, registry_.announced_version(c));
  }
}

void RemoteScoreFunction::retain(const std::set<int64_t>& components) {
  for (auto it = flight_.awaited.begin(); it != flight_.awaited.end();) {
    it = components.count(*it) ? std::next(it) : flight_.awaited.erase(it);
  }
}

const std::map<int64_t, std::string>& RemoteScoreFunction::quarantined() {
  for (auto q = quarantined_.begin(); q != quarantined_.end();) {
    const auto now = registry_.serving(q->first);
    if (now && now->actor_id != q->second) {
      // A restarted or replaced actor is a new process: it starts with a clean record.
      logger()->info("component {} is served by {} now, not {}: out of quarantine", q->first,
                     now->actor_id, q->second);
      q = quarantined_.erase(q);
    } else {
      ++q;
    }
  }
  return quarantined_;
}

void RemoteScoreFunction::drop(int64_t component, const std::string& why) {
  if (!flight_.awaited.erase(component)) return;
  flight_.dropped.insert(component);
  flight_.versions.erase(component);
  events_.push_back(why);
  logger()->warn("batch {}: {}; left out for the rest of the batch", flight_.batch_id, why);
}

std::map<int64_t, std::vector<float>> RemoteScoreFunction::run_step(
    const torch::Tensor& x, const std::vector<int64_t>& timesteps, const torch::Tensor& cond) {
  FDP_ASSERT(!timesteps.empty() && static_cast<int64_t>(timesteps.size()) == x.size(0),
             "{} timesteps for {} rows", timesteps.size(), x.size(0));
  // One request object for the router's life: assign() reuses its buffers, so a step
  // allocates nothing for the values it sends.
  auto& req = step_request_;
  req.router_id = flight_.router_id;
  req.request_id = flight_.batch_id;
  req.step_index = flight_.step;
  req.timestep = static_cast<uint32_t>(timesteps[0]);
  // One timestep for the whole batch unless its rows are at different steps.
  req.timesteps.clear();
  if (std::any_of(timesteps.begin(), timesteps.end(), [&](int64_t t) { return t != timesteps[0]; }))
    req.timesteps.assign(timesteps.begin(), timesteps.end());
  assign_values(req.noisy_actions, x);
  req.action_dims.assign(x.sizes().begin(), x.sizes().end());
  assign_values(req.conditioning, cond);
  req.conditioning_dims.assign(cond.sizes().begin(), cond.sizes().end());
  std::set<int64_t> targets = flight_.awaited;
  targets.insert(flight_.probes.begin(), flight_.probes.end());
  req.target_components.assign(targets.begin(), targets.end());
  flight_.numel = req.noisy_actions.size();
  flight_.answered.clear();

  std::map<int64_t, std::vector<float>> got;
  if (flight_.awaited.empty()) {
    ++flight_.step;
    return got;
  }
  const auto sent = Clock::now();
  const auto until = std::min(sent + step_deadline_, deadline_);
  req.deadline_ns = static_cast<uint64_t>(
      std::chrono::duration_cast<std::chrono::nanoseconds>(
          (std::chrono::system_clock::now() + (until - sent)).time_since_epoch())
          .count());
  step_sent_.push_back(sent);
  flight_.dims = req.action_dims;
  requests_.write(req);
  auto last_received = sent;
  while (got.size() < flight_.awaited.size()) {
    // An actor whose liveliness was lost (or which began draining) will not answer.
    std::vector<int64_t> gone;
    for (auto c : flight_.awaited) {
      if (!got.count(c) && !registry_.is_live(c)) gone.push_back(c);
    }
    for (auto c : gone) {
      drop(c, fmt::format("component {} gone (liveliness lost or draining) at step {}", c,
                          flight_.step));
    }
    if (got.size() >= flight_.awaited.size()) break;

    for (auto& item : mailbox_.wait(until)) {
      const auto& r = item.reply;
      const int64_t c = r.component_index;
      switch (check_reply(r, flight_)) {
        case ReplyVerdict::kOtherRouter:
          break;
        case ReplyVerdict::kPing:
          ping_reply(r);
          break;
        case ReplyVerdict::kProbe:
          probe_reply(r, item.received);
          break;
        case ReplyVerdict::kLate:
          ++drops_.late;
          break;
        case ReplyVerdict::kUnknownComponent:
          ++drops_.unknown_component;
          if (auto n = reply_log_.admit())
            logger()->warn("batch {} step {}: dropped a reply from unknown component {}{}",
                           flight_.batch_id, flight_.step, c, log::left_out(*n));
          break;
        case ReplyVerdict::kDuplicate:
          ++drops_.duplicate;
          break;
        case ReplyVerdict::kErrorStatus:
          ++drops_.error_status;
          drop(c, fmt::format("component {} answered step {} with status {}: {}", c, flight_.step,
                              static_cast<int>(r.status), tp::bounded_error(r.error)));
          break;
        case ReplyVerdict::kWrongShape:
          ++drops_.wrong_length;
          if (auto n = reply_log_.admit())
            logger()->warn(
                "batch {} step {}: dropped component {}'s reply: {} values with {} dims, "
                "expected {} with dims [{}]{}",
                flight_.batch_id, flight_.step, c, r.eps.size(), r.eps_dims.size(), flight_.numel,
                fmt::join(flight_.dims, ","), log::left_out(*n));
          break;
        case ReplyVerdict::kNonFinite:
          ++drops_.non_finite;
          if (auto n = reply_log_.admit())
            logger()->warn("batch {} step {}: dropped component {}'s reply: NaN or Inf in eps{}",
                           flight_.batch_id, flight_.step, c, log::left_out(*n));
          break;
        case ReplyVerdict::kStaleVersion: {
          ++drops_.stale_version;
          const auto known = flight_.versions.find(c);
          if (auto n = reply_log_.admit())
            logger()->warn(
                "batch {} step {}: dropped component {}'s reply: parameter version {} (announced "
                "{}, this batch {}){}",
                flight_.batch_id, flight_.step, c, r.parameter_version, flight_.announced[c],
                known == flight_.versions.end() ? std::string("-") : std::to_string(known->second),
                log::left_out(*n));
          break;
        }
        case ReplyVerdict::kAccepted:
          flight_.versions[c] = r.parameter_version;
          flight_.answered.insert(c);
          last_received = std::max(last_received, item.received);
          got[c] = std::move(item.reply.eps);  // checked; the mailbox gave us the copy
          reply_times_[c].add(
              std::chrono::duration<double, std::micro>(item.received - sent).count());
          break;
      }
    }
    if (Clock::now() >= until) break;
  }
  if (got.size() == flight_.awaited.size() && flight_.dropped.empty()) {
    step_times_.add(std::chrono::duration<double, std::micro>(last_received - sent).count());
  }
  std::vector<int64_t> missed;
  for (auto c : flight_.awaited) {
    if (!got.count(c)) missed.push_back(c);
  }
  for (auto c : missed) {
    ++drops_.missed_deadline;
    const auto ms = std::chrono::duration_cast<std::chrono::milliseconds>(until - sent).count();
    // Only an actor that has answered this router before is quarantined: a new one's first
    // replies can be lost while discovery completes (its reply writer not yet matched to our
    // reader), which says nothing about its speed.
    if (reply_times_.count(c) && reply_times_[c].count() > 0) {
      const auto who = registry_.serving(c);
      quarantined_[c] = who ? who->actor_id : "";
      drop(c, fmt::format("component {} missed the step {} deadline ({} ms); quarantined until "
                          "it answers a probe in time",
                          c, flight_.step, ms));
    } else {
      drop(c, fmt::format("component {} missed the step {} deadline ({} ms) before ever "
                          "answering",
                          c, flight_.step, ms));
    }
  }
  ++flight_.step;
  return got;
}

void RemoteScoreFunction::probe_reply(const tp::ScoreReply& r, Clock::time_point received) {
  ++drops_.probe_replies;
  const int64_t c = r.component_index;
  // Counted as any reply would be; only a valid one can readmit.
  if (r.status != tp::Status::kOk) {
    if (r.status != tp::Status::kDeadlineExceeded) ++drops_.error_status;
    return;
  }
  if (r.step_index >= step_sent_.size()) {
    ++drops_.late;
    return;
  }
  switch (check_payload(r, flight_.numel, flight_.dims)) {
    case ReplyVerdict::kAccepted:
      break;
    case ReplyVerdict::kNonFinite:
      ++drops_.non_finite;
      return;
    default:  // kWrongShape (the status was checked above)
      ++drops_.wrong_length;
      return;
  }
  if (r.parameter_version < registry_.announced_version(c)) {
    ++drops_.stale_version;
    return;
  }
  const auto took = received - step_sent_[r.step_index];
  if (took > step_deadline_ || !quarantined_.erase(c)) return;
  logger()->info(
      "batch {}: quarantined component {} answered step {} in {:.1f} ms; readmitted "
      "from the next batch",
      flight_.batch_id, c, r.step_index, std::chrono::duration<double, std::milli>(took).count());
}

torch::Tensor RemoteScoreFunction::compose_step(const torch::Tensor& x, int64_t timestep,
                                                const torch::Tensor& cond,
                                                const policy::ComponentPlan& plan) {
  return compose_rows(x, std::vector<int64_t>(x.size(0), timestep), cond, plan);
}

torch::Tensor RemoteScoreFunction::compose_rows(const torch::Tensor& x,
                                                const std::vector<int64_t>& timesteps,
                                                const torch::Tensor& cond,
                                                const policy::ComponentPlan& plan) {
  auto got = run_step(x, timesteps, cond);
  lost_rows_.clear();
  const int64_t n = static_cast<int64_t>(plan.components.size());
  const int64_t rows = x.size(0), chunk = x.numel() / std::max<int64_t>(rows, 1);
  auto weights = plan.weights.to(torch::kFloat32).contiguous();
  FDP_ASSERT(weights.dim() == 2 && weights.size(0) == rows && weights.size(1) == n,
             "plan weights [{}] for {} rows and {} components", fmt::join(weights.sizes(), ","),
             rows, n);
  std::vector<float> w(weights.data_ptr<float>(), weights.data_ptr<float>() + rows * n);
  std::vector<const float*> eps(n);
  std::vector<char> answered(n, 0);
  bool all = true;
  for (int64_t i = 0; i < n; ++i) {
    auto it = got.find(plan.components[i]);
    answered[i] = it != got.end();
    all = all && answered[i];
    eps[i] = answered[i] ? it->second.data() : nullptr;
  }
  const std::vector<float> zeros(all ? 0 : rows * chunk, 0.f);
  if (!all) {
    // Leave out what did not answer; a sample whose whole plan is gone is lost. The survivors'
    // weights are rescaled to keep the row's total (softmax: 1) when renormalising.
    for (int64_t i = 0; i < n; ++i) {
      if (!answered[i]) eps[i] = zeros.data();
    }
    for (int64_t r = 0; r < rows; ++r) {
      float total = 0.f, live = 0.f;
      for (int64_t i = 0; i < n; ++i) {
        total += w[r * n + i];
        if (!answered[i]) w[r * n + i] = 0.f;
        live += w[r * n + i];
      }
      if (live == 0.f) lost_rows_.insert(r);
      const float scale = !renormalise_ ? 1.f : live != 0.f ? total / live : 0.f;
      for (int64_t i = 0; i < n; ++i) w[r * n + i] *= scale;
    }
  }
  auto out = torch::empty(x.sizes(), torch::kFloat32);
  policy::compose_into(eps.data(), n, w.data(), rows, chunk, out.data_ptr<float>());
  return out;
}

torch::Tensor RemoteScoreFunction::operator()(const torch::Tensor& x, int64_t timestep,
                                              const torch::Tensor& cond,
                                              const std::vector<int64_t>& components) {
  auto got = run_step(x, std::vector<int64_t>(x.size(0), timestep), cond);
  std::vector<int64_t> dims{static_cast<int64_t>(components.size())};
  dims.insert(dims.end(), x.sizes().begin(), x.sizes().end());
  auto out = torch::empty(dims, torch::kFloat32);
  for (size_t i = 0; i < components.size(); ++i) {
    auto it = got.find(components[i]);
    if (it == got.end())
      fail("component {} did not answer step {}", components[i], flight_.step - 1);
    std::copy(it->second.begin(), it->second.end(), out.data_ptr<float>() + i * x.numel());
  }
  return out;
}

}  // namespace fdp::router
