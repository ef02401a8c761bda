#include "actor/actor.h"

#include <signal.h>
#include <unistd.h>

#include <algorithm>
#include <thread>

#include "common/bounded.h"
#include "common/error.h"
#include "common/log.h"
#include "common/log_limit.h"
#include "common/process_info.h"
#include "policy/checkpoint.h"
#include "policy/model.h"

namespace fdp::actor {
namespace tp = fdp::transport;
namespace {
auto logger() { return log::get("actor"); }
}  // namespace

Actor::Actor(const ActorOptions& options, std::shared_ptr<tp::Participant> participant)
    : options_(options),
      id_(process::make_id("actor" + std::to_string(options.component))),
      server_(options.await_parameters
                  ? policy::new_component(options.checkpoint, options.component, options.source)
                  : policy::load_component(options.checkpoint, options.component)),
      participant_(std::move(participant)) {
  if (!options.learner_key.empty()) {
    assembler_ = tp::ChunkAssembler(tp::ModuleVerifier::load(options.learner_key));
  }
  frozen_ = server_.component().frozen;
  awaiting_ = options.await_parameters;
  replies_ = participant_->create_writer<tp::ScoreReply>();
  announcements_ = participant_->create_writer<tp::ComponentAnnouncement>();
  statistics_ = participant_->create_writer<tp::Statistics>();
  announce(tp::ComponentState::kStarting);

  tp::ReaderCallbacks<tp::ControlCommand> ccb;
  ccb.on_data = [this](const tp::ControlCommand& c, const tp::SampleInfo& info) {
    if (info.valid_data) on_control(c);
  };
  control_ = participant_->create_reader<tp::ControlCommand>(ccb);
  // Answered on the middleware thread: one short computation per step keeps latency lowest.
  tp::ReaderCallbacks<tp::ScoreRequest> rcb;
  rcb.on_data = [this](const tp::ScoreRequest& r, const tp::SampleInfo& info) {
    if (info.valid_data) on_request(r);
  };
  requests_ = participant_->create_reader<tp::ScoreRequest>(rcb);
  tp::ReaderCallbacks<tp::ParameterChunk> pcb;
  pcb.on_data = [this](const tp::ParameterChunk& c, const tp::SampleInfo& info) {
    if (info.valid_data) on_chunk(c);
  };
  parameters_ = participant_->create_reader<tp::ParameterChunk>(pcb);
  const auto& c = server_.component();
  const auto arch = policy::architecture_name(c.policy.components(c.index));
  if (awaiting_) {
    logger()->info(
        "{}: new component {} ({}, like component {} of {}) waits for its first "
        "streamed version on domain {}",
        id_, c.index, arch, options_.source, options_.checkpoint, participant_->domain());
    return;
  }
  std::lock_guard<std::mutex> lock(stats_mutex_);
  announce(tp::ComponentState::kServing);
  logger()->info("{} serving component {} of {} ({}, version {}, {}frozen) on domain {}", id_,
                 c.index, options_.checkpoint, arch, c.parameter_version, frozen_ ? "" : "not ",
                 participant_->domain());
}

Actor::~Actor() = default;

tp::ScoreReply Actor::refusal(const tp::ScoreRequest& r, std::string why) const {
  tp::ScoreReply reply;
  reply.router_id = r.router_id;
  reply.request_id = r.request_id;
  reply.step_index = r.step_index;
  reply.component_index = static_cast<uint32_t>(server_.component_index());
  reply.parameter_version = server_.parameter_version();
  reply.status = tp::Status::kUnavailable;
  reply.error = std::move(why);
  return reply;
}

void Actor::on_request(const tp::ScoreRequest& r) {
  if (awaiting_) {
    // Not announced as serving, so no router should target it; one that does is told why.
    const auto me = static_cast<uint32_t>(server_.component_index());
    const auto& t = r.target_components;
    if (!t.empty() && std::find(t.begin(), t.end(), me) == t.end()) return;
    replies_.write(refusal(r, fmt::format("{} has no parameter version yet", id_)));
    return;
  }
  {
    std::lock_guard<std::mutex> lock(stats_mutex_);
    last_request_ = std::chrono::steady_clock::now();
    if (!draining_) {
      // An oversized router id is refused by handle(); it is not kept.
      if (r.step_index == 0 && !tp::is_readiness_ping(r) &&
          tp::id_problem("router_id", r.router_id).empty()) {
        if (!started_.count(r.router_id)) {
          bounded::make_room(started_, ScoreServer::kMaxPins,
                             [](const Started& s) { return s.at; });
        }
        started_[r.router_id] = {r.request_id, last_request_};
      }
    } else if (auto it = started_.find(r.router_id);
               it == started_.end() || it->second.request_id != r.request_id) {
      // A request begun after the drain started: refuse it so the router does not wait.
      ++refused_;
      replies_.write(refusal(r, fmt::format("{} is draining", id_)));
      return;
    }
  }
  auto reply = server_.handle(r);
  if (!reply) return;
  {
    std::lock_guard<std::mutex> lock(stats_mutex_);
    if (tp::is_readiness_ping(r)) {
      ++pings_;
    } else if (reply->status == tp::Status::kOk) {
      ++served_;
      compute_us_.add(reply->compute_us);
    } else if (reply->status == tp::Status::kDeadlineExceeded) {
      ++expired_;
    } else {
      ++bad_requests_;
    }
  }
  if (const long delay = inject_delay_ms_; delay > 0 && reply->status == tp::Status::kOk) {
    std::this_thread::sleep_for(std::chrono::milliseconds(delay));
  }
  if (reply->status == tp::Status::kDeadlineExceeded) {
    logger()->debug("{}: {}", id_, reply->error);  // routine after a stall; counted
  } else if (reply->status != tp::Status::kOk) {
    if (auto n = request_log_.admit())
      logger()->warn("{}: {}{}", id_, reply->error, log::left_out(*n));
  }
  // Just after start-up the router's reply reader may not be matched yet (discovery is
  // asynchronous); a reply written now would be lost.
  if (replies_.matched_count() == 0) replies_.wait_for_matched(1, std::chrono::milliseconds(2000));
  replies_.write(*reply);
}

void Actor::on_control(const tp::ControlCommand& c) {
  if (!c.target_id.empty() && c.target_id != id_) return;
  const bool named = c.target_id == id_ || c.component_index == server_.component_index();
  if (!named && c.component_index >= 0) return;
  // What changes an actor's state must name it (its component or its id): one command without
  // a target must not freeze or stop every actor of a graph. Status requests may go to all.
  if (!named && c.command != tp::Command::kStatus) {
    if (auto n = request_log_.admit())
      logger()->warn("{}: refused command {} ({}) from {}: it names no component or actor{}", id_,
                     c.command_id, static_cast<int>(c.command),
                     c.sender_id.substr(0, tp::kMaxIdBytes), log::left_out(*n));
    ++control_refused_;
    return;
  }
  switch (c.command) {
    case tp::Command::kFreeze:
    case tp::Command::kUnfreeze: {
      const bool frozen = c.command == tp::Command::kFreeze;
      if (frozen_.exchange(frozen) != frozen) {
        logger()->info("{}: component {} {} (command {} from {})", id_, server_.component_index(),
                       frozen ? "frozen" : "unfrozen", c.command_id, c.sender_id);
      }
      std::lock_guard<std::mutex> lock(stats_mutex_);
      announce(state_);
      break;
    }
    case tp::Command::kStatus: {
      {
        std::lock_guard<std::mutex> lock(stats_mutex_);
        announce(state_);
      }
      publish_statistics();
      break;
    }
    case tp::Command::kShutdown:
      logger()->info("{}: shutdown requested by {}", id_, c.sender_id);
      shutdown_requested_ = true;
      break;
    case tp::Command::kCustom: {
      // Fault injection for tests and drills: "inject-delay-ms=N" holds every computed reply N
      // ms (an actor that is alive but slow), 0 ends it.
      const std::string key = "inject-delay-ms=";
      if (c.argument.rfind(key, 0) != 0) break;
      try {
        const long ms = std::stol(c.argument.substr(key.size()));
        if (ms < 0 || ms > 600000) throw std::out_of_range("delay");
        inject_delay_ms_ = ms;
        logger()->warn("{}: replies held {} ms from now (command {} from {})", id_, ms,
                       c.command_id, c.sender_id);
      } catch (const std::exception&) {
        logger()->warn("{}: refused '{}' from {}: expected inject-delay-ms=0..600000", id_,
                       c.argument, c.sender_id);
      }
      break;
    }
    default:
      break;
  }
}

void Actor::announce(tp::ComponentState state) {
  state_ = state;
  tp::ComponentAnnouncement a;
  a.component_index = static_cast<uint32_t>(server_.component_index());
  a.architecture_hash = server_.architecture_hash();
  a.parameter_version = server_.parameter_version();
  a.frozen = frozen_;
  a.host = process::hostname();
  a.pid = process::pid();
  a.state = state;
  a.actor_id = id_;
  announcements_.write(a);
}

void Actor::on_chunk(const tp::ParameterChunk& c) {
  const std::string mine = policy::component_module(server_.component_index());
  if (c.module_name != mine) return;
  std::lock_guard<std::mutex> lock(stats_mutex_);
  if (frozen_) {
    if (c.chunk_index == 0) {
      ++updates_ignored_frozen_;
      if (auto n = stream_log_.admit())
        logger()->info("{}: frozen, ignoring version {} of {}{}", id_, c.version, mine,
                       log::left_out(*n));
    }
    return;
  }
  std::string error;
  auto module = assembler_.add(c, &error);
  if (!error.empty()) {
    ++updates_rejected_;
    if (auto n = stream_log_.admit())
      logger()->warn("{}: discarded a streamed version: {}; version {} keeps serving{}", id_, error,
                     server_.parameter_version(), log::left_out(*n));
    return;
  }
  if (!module) return;  // more chunks to come
  try {
    const std::string where = fmt::format("streamed {} version {}", mine, module->version);
    auto m = policy::checkpoint::decode_module(module->bytes, where);
    if (m.arch_hash != server_.architecture_hash()) {
      fail("{}: architecture hash {:016x}, this actor serves {:016x}", where, m.arch_hash,
           server_.architecture_hash());
    }
    const auto& comp = server_.component();
    auto stack = policy::make_component_stack(comp.policy.components(comp.index), comp.shape, 1);
    stack->load_row(0, m.tensors, where);
    stack->eval();
    assembler_.accepted(mine, module->version);  // validated: refused versions are not recorded
    // Current at once: requests in progress keep the version they began with (ScoreServer).
    server_.replace(std::move(stack), module->version);
    ++updates_applied_;
    logger()->info("{}: now serving parameter version {}", id_, module->version);
    if (awaiting_.exchange(false)) state_ = tp::ComponentState::kServing;
    announce(state_);
  } catch (const std::exception& e) {
    ++updates_rejected_;
    if (auto n = stream_log_.admit())
      logger()->warn("{}: discarded a streamed version: {}; version {} keeps serving{}", id_,
                     e.what(), server_.parameter_version(), log::left_out(*n));
  }
}

void Actor::reannounce() {
  std::lock_guard<std::mutex> lock(stats_mutex_);
  if (!draining_) announce(state_);
}

void Actor::publish_statistics() {
  tp::Statistics s;
  s.source_id = id_;
  s.time_ns = std::chrono::duration_cast<std::chrono::nanoseconds>(
                  std::chrono::system_clock::now().time_since_epoch())
                  .count();
  auto add = [&](const char* name, double v) {
    s.names.emplace_back(name);
    s.values.push_back(v);
  };
  {
    std::lock_guard<std::mutex> lock(stats_mutex_);
    add("component_index", static_cast<double>(server_.component_index()));
    add("parameter_version", static_cast<double>(server_.parameter_version()));
    add("frozen", frozen_ ? 1 : 0);
    add("score_requests", static_cast<double>(served_));
    add("bad_requests", static_cast<double>(bad_requests_));
    add("readiness_pings", static_cast<double>(pings_));
    add("expired_requests", static_cast<double>(expired_));
    add("refused_while_draining", static_cast<double>(refused_));
    add("updates_applied", static_cast<double>(updates_applied_));
    add("updates_rejected", static_cast<double>(updates_rejected_));
    add("updates_ignored_frozen", static_cast<double>(updates_ignored_frozen_));
    add("control_refused", static_cast<double>(control_refused_));
    add("pinned_requests", static_cast<double>(server_.pinned_requests()));
    add("compute_p50_us", compute_us_.percentile(0.5));
    add("compute_p90_us", compute_us_.percentile(0.9));
  }
  add("peak_rss_mb", static_cast<double>(process::peak_rss_bytes()) / (1 << 20));
  add("rss_mb", static_cast<double>(process::current_rss_bytes()) / (1 << 20));
  statistics_.write(s);
}

void Actor::drain() {
  {
    std::lock_guard<std::mutex> lock(stats_mutex_);
    draining_ = true;
    announce(tp::ComponentState::kDraining);
  }
  const auto start = std::chrono::steady_clock::now();
  while (std::chrono::steady_clock::now() - start < options_.drain_timeout) {
    {
      std::lock_guard<std::mutex> lock(stats_mutex_);
      if (std::chrono::steady_clock::now() - last_request_ > options_.drain_idle) break;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  publish_statistics();
  tp::ComponentAnnouncement key;
  key.component_index = static_cast<uint32_t>(server_.component_index());
  {
    std::lock_guard<std::mutex> lock(stats_mutex_);
    state_ = tp::ComponentState::kStopped;
  }
  announcements_.dispose(key);
  logger()->info("{}: drained after {} score requests; announcement disposed", id_, served_);
}

}  // namespace fdp::actor
