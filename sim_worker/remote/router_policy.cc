#include "sim_worker/remote/router_policy.h"

#include "common/stats.h"

#include <algorithm>
#include <cmath>
#include <thread>

#include "common/error.h"
#include "common/log.h"
#include "common/process_info.h"
#include "sim_worker/layout.h"

namespace fdp::sim::remote {

namespace tp = fdp::transport;
using Clock = std::chrono::steady_clock;

namespace {

std::string default_client_prefix() { return process::make_id("sim"); }

const char* status_name(tp::Status s) {
  switch (s) {
    case tp::Status::kOk:
      return "ok";
    case tp::Status::kBadRequest:
      return "bad request";
    case tp::Status::kUnknownComponent:
      return "unknown component";
    case tp::Status::kUnavailable:
      return "unavailable";
    case tp::Status::kDeadlineExceeded:
      return "deadline exceeded";
    case tp::Status::kInternal:
      return "internal";
  }
  return "unknown status";
}

std::string dims_str(const std::vector<uint32_t>& d) {
  return "[" + fmt::format("{}", fmt::join(d, ", ")) + "]";
}

}  // namespace

double RouterStats::latency_percentile(double q) const { return stats::percentile(latency_us, q); }

void RouterStats::merge(const RouterStats& o) {
  requests += o.requests;
  sent += o.sent;
  retries += o.retries;
  degraded += o.degraded;
  stale += o.stale;
  latency_us.insert(latency_us.end(), o.latency_us.begin(), o.latency_us.end());
}

// ---------------------------------------------------------------------------------------------

RouterLink::RouterLink(std::shared_ptr<tp::Participant> participant, std::string client_prefix)
    : participant_(std::move(participant)),
      client_prefix_(client_prefix.empty() ? default_client_prefix() : std::move(client_prefix)) {
  FDP_ASSERT(participant_, "RouterLink needs a participant");
  requests_ = participant_->create_writer<tp::ActionRequest>();
  results_ = participant_->create_writer<tp::EpisodeResult>();
  tp::ReaderCallbacks<tp::ActionReply> cb;
  cb.on_data = [this](const tp::ActionReply& r, const tp::SampleInfo& info) {
    if (info.valid_data) on_reply(r);
  };
  replies_ = participant_->create_reader<tp::ActionReply>(cb);
}

RouterLink::~RouterLink() {
  // The reader goes first so that no callback runs into a half-destroyed link.
  replies_ = {};
  // Reliable delivery of the last EpisodeResults: give the writer a moment to repeat a lost
  // sample (heartbeat 50 ms) before the participant goes away.
  if (published_ && results_.matched_count() > 0)
    std::this_thread::sleep_for(std::chrono::milliseconds(200));
}

std::string RouterLink::where() const {
  return fmt::format("domain {} ({}), topic {}", participant_->domain(),
                     tp::to_string(participant_->vendor()), requests_.topic());
}

void RouterLink::wait_for_router(std::chrono::milliseconds timeout) {
  {
    std::lock_guard<std::mutex> lock(mu_);
    if (router_seen_) return;
  }
  const auto t0 = Clock::now();
  if (!requests_.wait_for_matched(1, timeout)) {
    fail(
        "no router on domain {} ({}): no reader of topic {} matched within {} ms (is fdp_router "
        "running with the same --dds-profile, --topic-prefix and --partition?)",
        participant_->domain(), tp::to_string(participant_->vendor()), requests_.topic(),
        timeout.count());
  }
  // A volatile reply reader matched after the router wrote would miss the reply (a retry would
  // recover); wait for it within the same bound.
  const auto left =
      std::max(std::chrono::milliseconds(0),
               timeout - std::chrono::duration_cast<std::chrono::milliseconds>(Clock::now() - t0));
  if (!replies_.wait_for_matched(1, left))
    fdp::log::get("sim")->warn("router on {}: its {} writer did not match within {} ms", where(),
                               replies_.topic(), timeout.count());
  fdp::log::get("sim")->info("router found on {} after {:.0f} ms", where(),
                             std::chrono::duration<double, std::milli>(Clock::now() - t0).count());
  std::lock_guard<std::mutex> lock(mu_);
  router_seen_ = true;
}

void RouterLink::publish(const tp::EpisodeResult& result) {
  // Volatile topic: a listener started before us may still be discovering our writer; give it a
  // moment before the first result (bounded, so a run nobody listens to loses at most that).
  bool first = false;
  {
    std::lock_guard<std::mutex> lock(mu_);
    first = !published_;
  }
  if (first && results_.matched_count() == 0)
    results_.wait_for_matched(1, std::chrono::milliseconds(2000));
  results_.write(result);
  std::lock_guard<std::mutex> lock(mu_);
  published_ = true;
}

RouterStats RouterLink::stats() const {
  std::lock_guard<std::mutex> lock(mu_);
  return stats_;
}

uint64_t RouterLink::foreign_replies() const {
  std::lock_guard<std::mutex> lock(mu_);
  return foreign_;
}

std::string RouterLink::attach(std::shared_ptr<Mailbox> mailbox) {
  std::lock_guard<std::mutex> lock(mu_);
  const std::string id = fmt::format("{}-{}", client_prefix_, next_client_++);
  mailboxes_[id] = std::move(mailbox);
  return id;
}

void RouterLink::detach(const std::string& client_id, const RouterStats& stats) {
  std::lock_guard<std::mutex> lock(mu_);
  mailboxes_.erase(client_id);
  stats_.merge(stats);
}

void RouterLink::send(const tp::ActionRequest& request) { requests_.write(request); }

void RouterLink::on_reply(const tp::ActionReply& reply) {
  std::shared_ptr<Mailbox> box;
  {
    std::lock_guard<std::mutex> lock(mu_);
    auto it = mailboxes_.find(reply.client_id);
    if (it == mailboxes_.end()) {
      ++foreign_;
      return;
    }
    box = it->second;
  }
  {
    std::lock_guard<std::mutex> lock(box->mu);
    box->replies.push_back(reply);
  }
  box->cv.notify_one();
}

// ---------------------------------------------------------------------------------------------

RouterPolicy::RouterPolicy(std::shared_ptr<RouterLink> link, RouterPolicyOptions options)
    : link_(std::move(link)), options_(options), mailbox_(std::make_shared<RouterLink::Mailbox>()) {
  FDP_ASSERT(link_, "RouterPolicy needs a RouterLink");
  if (options_.n_obs_steps < 1)
    fail("router policy: --n-obs-steps must be >= 1, got {}", options_.n_obs_steps);
  if (options_.retries < 0) fail("router policy: --retries must be >= 0, got {}", options_.retries);
  if (options_.act_ahead < 0 || options_.act_ahead > 64)
    fail("router policy: --act-ahead must be in [0, 64], got {}", options_.act_ahead);
  if (options_.request_timeout.count() <= 0)
    fail("router policy: --request-timeout-ms must be positive, got {}",
         options_.request_timeout.count());
  client_id_ = link_->attach(mailbox_);
}

RouterPolicy::~RouterPolicy() { link_->detach(client_id_, stats_); }

uint64_t RouterPolicy::request_seed(uint64_t episode_seed, uint64_t request_index) {
  return action_request_seed(episode_seed, request_index);
}

void RouterPolicy::reset(const Task& /*task*/, uint64_t seed) {
  episode_seed_ = seed;
  episode_requests_ = 0;
  pending_.reset();  // a chunk begun for the last episode: its reply will be stale
}

tp::ActionRequest RouterPolicy::make_request(const std::vector<const Observation*>& history) {
  const int n = options_.n_obs_steps;
  if (static_cast<int>(history.size()) != n)
    fail("router policy {}: expected {} observations, got {}", client_id_, n, history.size());
  tp::ActionRequest req;
  req.client_id = client_id_;
  req.task_id = static_cast<uint32_t>(history.back()->task_id);
  req.observation.reserve(static_cast<size_t>(n) * kObsDim);
  bool images = true;
  for (const Observation* o : history) {
    if (o->task_id != history.back()->task_id)
      fail("router policy {}: observation history mixes task ids {} and {}", client_id_, o->task_id,
           history.back()->task_id);
    for (double v : o->low_dim) req.observation.push_back(static_cast<float>(v));
    images = images && !o->rgb.empty() && o->width == history[0]->width &&
             o->height == history[0]->height &&
             o->rgb.size() == static_cast<size_t>(o->width) * o->height * 3;
  }
  req.observation_dims = {static_cast<uint32_t>(n), static_cast<uint32_t>(kObsDim)};
  if (images) {
    for (const Observation* o : history)
      req.image.insert(req.image.end(), o->rgb.begin(), o->rgb.end());
    req.image_dims = {static_cast<uint32_t>(n), static_cast<uint32_t>(history[0]->height),
                      static_cast<uint32_t>(history[0]->width), 3};
  }
  req.seed = request_seed(episode_seed_, episode_requests_++);
  req.top_k = options_.top_k;
  req.deadline_us = options_.deadline_us;
  return req;
}

void RouterPolicy::send_attempt(Pending& p) {
  p.request.request_id = next_request_id_++;
  p.request.sent_time_ns = std::chrono::duration_cast<std::chrono::nanoseconds>(
                               std::chrono::system_clock::now().time_since_epoch())
                               .count();
  if (p.request.request_id > p.first_id) ++stats_.retries;
  p.sent_at.push_back(Clock::now());
  link_->send(p.request);
  ++stats_.sent;
}

std::vector<Action> RouterPolicy::act(const std::vector<const Observation*>& history) {
  begin_act(history);
  return finish_act(0);
}

void RouterPolicy::begin_act(const std::vector<const Observation*>& history) {
  if (pending_) fail("router policy {}: a chunk was begun and not taken", client_id_);
  Pending p;
  p.request = make_request(history);
  link_->wait_for_router(options_.wait_router);
  p.first_id = next_request_id_;
  p.started = Clock::now();
  send_attempt(p);
  pending_ = std::move(p);
}

std::vector<Action> RouterPolicy::finish_act(int executed) {
  if (!pending_) fail("router policy {}: finish_act without begin_act", client_id_);
  Pending p = std::move(*pending_);
  pending_.reset();
  auto log = fdp::log::get("sim");
  // kUnavailable (a router that is restarting, or has no live component yet) is retried with
  // back-off within the same total budget as timeouts: (retries + 1) request timeouts.
  const auto budget_end = p.started + (options_.retries + 1) * options_.request_timeout;
  int timeouts = 0, unavailable = 0;
  std::string last_unavailable;
  while (true) {
    const auto deadline = p.sent_at.back() + options_.request_timeout;
    bool retry_unavailable = false;
    std::unique_lock<std::mutex> lock(mailbox_->mu);
    while (!retry_unavailable) {
      while (!mailbox_->replies.empty()) {
        tp::ActionReply reply = std::move(mailbox_->replies.front());
        mailbox_->replies.pop_front();
        if (reply.request_id < p.first_id || reply.request_id > p.request.request_id) {
          ++stats_.stale;
          log->debug("router policy {}: ignoring reply to request {} (waiting for {}..{})",
                     client_id_, reply.request_id, p.first_id, p.request.request_id);
          continue;
        }
        if (reply.status == tp::Status::kUnavailable) {
          ++unavailable;
          last_unavailable = reply.error;
          retry_unavailable = true;
          break;
        }
        lock.unlock();
        const auto now = Clock::now();
        if (reply.status != tp::Status::kOk)
          fail("router on {}: request {} of client {} failed with status {} ({}): {}",
               link_->where(), reply.request_id, client_id_, static_cast<int>(reply.status),
               status_name(reply.status), reply.error.empty() ? "(no error text)" : reply.error);
        auto rows = execute_rows(reply, executed);
        ++stats_.requests;
        if (reply.degraded) {
          ++stats_.degraded;
          log->debug("router policy {}: request {} answered degraded ({} components)", client_id_,
                     reply.request_id, reply.components_used.size());
        }
        stats_.latency_us.push_back(std::chrono::duration<double, std::micro>(
                                        now - p.sent_at[reply.request_id - p.first_id])
                                        .count());
        return rows;
      }
      if (retry_unavailable) break;
      if (mailbox_->cv.wait_until(lock, deadline) == std::cv_status::timeout &&
          mailbox_->replies.empty())
        break;
    }
    lock.unlock();
    if (retry_unavailable) {
      const auto backoff = std::min<std::chrono::milliseconds>(
          std::chrono::milliseconds(100) * (1 << std::min(unavailable, 4)),
          options_.request_timeout);
      if (Clock::now() + backoff >= budget_end) {
        fail("router on {}: client {} was answered unavailable {} times in {:.0f} ms: {}",
             link_->where(), client_id_, unavailable,
             std::chrono::duration<double, std::milli>(Clock::now() - p.started).count(),
             last_unavailable);
      }
      log->warn("router policy {}: router unavailable ({}); retrying in {} ms", client_id_,
                last_unavailable, backoff.count());
      std::this_thread::sleep_for(backoff);
      send_attempt(p);
      continue;
    }
    if (++timeouts > options_.retries) break;
    log->warn("router policy {}: no reply within {} ms, resending ({} of {})", client_id_,
              options_.request_timeout.count(), timeouts, options_.retries);
    send_attempt(p);
  }
  const double waited = std::chrono::duration<double, std::milli>(Clock::now() - p.started).count();
  fail(
      "router on {}: no reply to client {} for requests {}..{} ({} attempts of {} ms each, "
      "{:.0f} ms in all)",
      link_->where(), client_id_, p.first_id, next_request_id_ - 1, timeouts,
      options_.request_timeout.count(), waited);
}

std::vector<Action> RouterPolicy::execute_rows(const tp::ActionReply& r, int skip) const {
  const auto bad = [&](const std::string& why) {
    fail("router on {}: bad reply to request {} of client {}: {}", link_->where(), r.request_id,
         client_id_, why);
  };
  // [horizon, action_dim], or [1, horizon, action_dim] (a batch of this one request).
  std::vector<uint32_t> d = r.action_dims;
  if (d.size() == 3 && d[0] == 1) d.erase(d.begin());
  if (d.size() != 2)
    bad(fmt::format("action_dims {} should be [horizon, {}]", dims_str(r.action_dims), kActionDim));
  const uint32_t horizon = d[0], dim = d[1];
  if (dim != static_cast<uint32_t>(kActionDim))
    bad(fmt::format("action_dim {} (action_dims {}), expected {}", dim, dims_str(r.action_dims),
                    kActionDim));
  if (r.actions.size() != static_cast<size_t>(horizon) * dim)
    bad(fmt::format("{} action values for action_dims {}", r.actions.size(),
                    dims_str(r.action_dims)));
  if (r.execute_count < 1)
    bad(fmt::format("execute_count {} (execute_from {}), expected >= 1", r.execute_count,
                    r.execute_from));
  if (static_cast<uint64_t>(r.execute_from) + r.execute_count > horizon)
    bad(fmt::format("rows [{}, {}) to execute lie outside the chunk of {} rows", r.execute_from,
                    static_cast<uint64_t>(r.execute_from) + r.execute_count, horizon));
  // Acting ahead: the first `skip` rows were for steps taken while this chunk was computed.
  // The window moves by `skip` and keeps its length as far as the horizon allows.
  const uint64_t from = static_cast<uint64_t>(r.execute_from) + skip;
  if (skip < 0 || from >= horizon)
    fail(
        "router policy {}: acting {} actions ahead leaves nothing of a chunk of {} rows "
        "executed from row {} (act_ahead must be below {})",
        client_id_, skip, horizon, r.execute_from, horizon - r.execute_from);
  const uint32_t count = static_cast<uint32_t>(std::min<uint64_t>(r.execute_count, horizon - from));
  std::vector<Action> out(count);
  for (uint32_t i = 0; i < count; ++i) {
    const size_t row = from + i;
    for (int k = 0; k < kActionDim; ++k) {
      const float v = r.actions[row * dim + k];
      if (!std::isfinite(v)) bad(fmt::format("action row {} column {} is {}", row, k, v));
      out[i][k] = v;
    }
  }
  return out;
}

}  // namespace fdp::sim::remote
