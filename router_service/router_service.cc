#include "router_service/router_service.h"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <set>
#include <thread>

#include <ATen/CPUGeneratorImpl.h>

#include "common/error.h"
#include "common/log.h"
#include "common/process_info.h"
#include "policy/model.h"
#include "policy/single_component.h"
#include "router_service/request.h"

namespace fdp::router {
namespace tp = fdp::transport;
namespace {
auto logger() { return log::get("router"); }

int64_t now_ns() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             std::chrono::system_clock::now().time_since_epoch())
      .count();
}

std::vector<uint64_t> architecture_hashes(const pb::PolicyConfig& c) {
  const auto shape = policy::component_shape(c);
  std::vector<uint64_t> out;
  for (const auto& comp : c.components()) out.push_back(policy::architecture_hash(comp, shape));
  return out;
}

}  // namespace

RouterService::RouterService(const RouterOptions& options,
                             std::shared_ptr<tp::Participant> participant)
    : options_(options),
      id_(process::make_id("router")),
      other_routers_(participant->create_reader<tp::ActionReply>()),
      policy_(policy::Policy::load(options.checkpoint, {.training_state = false})),
      participant_(std::move(participant)),
      registry_(architecture_hashes(policy_.config())),
      mailbox_(id_) {
  policy_.inference_model().train(false);
  if (options_.steps < 0 || options_.steps > policy_.schedule().train_steps()) {
    fail("--steps {}: expected 0 (config) or 1..{}", options_.steps,
         policy_.schedule().train_steps());
  }
  refuse_if_another_router();
  if (!options_.learner_key.empty()) {
    assembler_ = tp::ChunkAssembler(tp::ModuleVerifier::load(options_.learner_key));
  }
  registry_.set_on_change([this] { mailbox_.wake(); });
  replies_ = participant_->create_writer<tp::ActionReply>();
  statistics_ = participant_->create_writer<tp::Statistics>();
  score_ = std::make_unique<RemoteScoreFunction>(
      id_, participant_->create_writer<tp::ScoreRequest>(), mailbox_, registry_,
      options_.step_deadline, policy_.inference_model().router()->softmax_mode());

  tp::ReaderCallbacks<tp::ScoreReply> scb;
  scb.on_data = [this](const tp::ScoreReply& r, const tp::SampleInfo& info) {
    if (info.valid_data) mailbox_.push(r);
  };
  score_replies_ = participant_->create_reader<tp::ScoreReply>(scb);
  tp::ReaderCallbacks<tp::ComponentAnnouncement> acb;
  acb.on_data = [this](const tp::ComponentAnnouncement& a, const tp::SampleInfo& info) {
    registry_.on_announcement(a, info);
  };
  acb.on_liveliness = [this](const tp::LivelinessEvent& e) { registry_.on_liveliness(e); };
  announcements_ = participant_->create_reader<tp::ComponentAnnouncement>(acb);
  tp::ReaderCallbacks<tp::ActionRequest> rcb;
  rcb.on_data = [this](const tp::ActionRequest& r, const tp::SampleInfo& info) {
    if (info.valid_data) on_request(r);
  };
  requests_ = participant_->create_reader<tp::ActionRequest>(rcb);
  for (const auto& name : {"encoder", "router"}) {
    module_versions_[name] = policy_.inference_module(name).param_version;
  }
  tp::ReaderCallbacks<tp::ParameterChunk> pcb;
  pcb.on_data = [this](const tp::ParameterChunk& ch, const tp::SampleInfo& info) {
    if (info.valid_data) on_chunk(ch);
  };
  parameters_ = participant_->create_reader<tp::ParameterChunk>(pcb);
  const auto& c = policy_.config();
  logger()->info(
      "{}: {} with {} components, {} {} steps, on domain {}", id_, options_.checkpoint,
      c.components_size(), options_.steps > 0 ? options_.steps : c.scheduler().inference_steps(),
      options_.ddpm || c.scheduler().kind() == pb::SchedulerConfig::DDPM ? "DDPM" : "DDIM",
      participant_->domain());
}

RouterService::~RouterService() { stop(); }

void RouterService::refuse_if_another_router() {
  // A small checkpoint loads faster than Fast DDS matches endpoints on a busy host: without this
  // wait a second router started beside a running one in 2 of 6 tries.
  while (other_routers_.matched_count() == 0 && Clock::now() < looking_since_ + kDiscoveryGrace) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  // A predecessor killed -9 stays matched until its participant lease runs out: wait that long
  // before calling it a second router.
  const auto lease = participant_->options().participant_lease + std::chrono::seconds(1);
  const auto until = Clock::now() + lease;
  while (other_routers_.matched_count() > 0 && Clock::now() < until) {
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  if (const int n = other_routers_.matched_count(); n > 0) {
    fail(
        "another router already serves domain {} topic prefix '{}' ({} action-reply writer{} "
        "matched for {} ms): one router per domain and prefix (use another --domain or "
        "--topic-prefix)",
        participant_->domain(), participant_->options().topic_prefix, n, n == 1 ? "" : "s",
        std::chrono::duration_cast<std::chrono::milliseconds>(lease).count());
  }
  other_routers_ = {};
}

void RouterService::stop() {
  stopping_ = true;
  queue_cv_.notify_all();
}

void RouterService::on_request(const tp::ActionRequest& r) {
  if (stopping_) {
    reply_error(r, tp::Status::kUnavailable, id_ + " is shutting down");
    return;
  }
  // Refused before it is queued: the queue would keep up to max_queue copies of the id.
  if (auto why = tp::id_problem("client_id", r.client_id); !why.empty()) {
    ++refused_bad_id_;
    reply_error(r, tp::Status::kBadRequest, why);
    return;
  }
  size_t depth = 0;
  {
    std::lock_guard<std::mutex> lock(queue_mutex_);
    depth = queue_.size();
    if (depth < options_.max_queue) queue_.push_back({r, Clock::now()});
  }
  if (depth >= options_.max_queue) {
    ++refused_queue_full_;
    reply_error(r, tp::Status::kUnavailable,
                fmt::format("{}: queue full ({} requests waiting, at most {})", id_, depth,
                            options_.max_queue));
    return;
  }
  queue_cv_.notify_one();
}

void RouterService::reply_error(const tp::ActionRequest& r, tp::Status status,
                                const std::string& error) {
  tp::ActionReply reply;
  reply.client_id = r.client_id;
  reply.request_id = r.request_id;
  reply.status = status;
  reply.error = error;
  reply.degraded = true;
  reply.sent_time_ns = r.sent_time_ns;
  replies_.write(reply);
}

void RouterService::run() {
  next_stats_ = Clock::now() + options_.stats_period;
  while (!stopping_) {
    std::vector<Pending> batch;
    {
      std::unique_lock<std::mutex> lock(queue_mutex_);
      queue_cv_.wait_until(lock, next_stats_, [&] { return stopping_ || !queue_.empty(); });
      if (!queue_.empty() && !options_.join_in_flight && options_.batch_window.count() > 0 &&
          last_batch_ > 1) {
        const size_t want = std::min<size_t>(last_batch_, options_.max_batch);
        const auto window = std::min<Clock::duration>(options_.batch_window, last_service_ / 5);
        queue_cv_.wait_until(lock, queue_.front().received + window,
                             [&] { return stopping_ || queue_.size() >= want; });
      }
      while (!queue_.empty() && static_cast<int>(batch.size()) < options_.max_batch) {
        batch.push_back(std::move(queue_.front()));
        queue_.pop_front();
      }
    }
    if (!batch.empty()) last_batch_ = batch.size();
    if (batch.empty() && !stopping_) {
      // Idle: streamed versions need not wait for the next request.
      torch::NoGradGuard no_grad;
      apply_pending_modules();
      try_grow();
    }
    if (!batch.empty() && !stopping_) {
      const auto start = Clock::now();
      serve(batch);
      last_service_ = Clock::now() - start;
    } else {
      for (auto& p : batch) reply_error(p.request, tp::Status::kUnavailable, id_ + " is stopping");
    }
    if (Clock::now() >= next_stats_) {
      publish_statistics();
      next_stats_ = Clock::now() + options_.stats_period;
    }
  }
  std::deque<Pending> rest;
  {
    std::lock_guard<std::mutex> lock(queue_mutex_);
    rest.swap(queue_);
  }
  for (auto& p : rest) reply_error(p.request, tp::Status::kUnavailable, id_ + " is shutting down");
  publish_statistics();
}

void RouterService::on_chunk(const tp::ParameterChunk& ch) {
  if (ch.module_name != "encoder" && ch.module_name != "router") return;
  std::lock_guard<std::mutex> lock(modules_mutex_);
  std::string error;
  auto m = assembler_.add(ch, &error);
  if (!error.empty()) {
    ++updates_rejected_;
    if (auto n = stream_log_.admit())
      logger()->warn("discarded a streamed version: {}; the current one keeps serving{}", error,
                     log::left_out(*n));
    return;
  }
  if (!m) return;
  try {
    pending_modules_.push_back(policy::checkpoint::decode_module(
        m->bytes, fmt::format("streamed {} version {}", m->module_name, m->version)));
    pending_modules_.back().param_version = m->version;
  } catch (const std::exception& e) {
    ++updates_rejected_;
    if (auto n = stream_log_.admit())
      logger()->warn("discarded a streamed version: {}{}", e.what(), log::left_out(*n));
  }
}

bool RouterService::modules_pending() {
  std::lock_guard<std::mutex> lock(modules_mutex_);
  return !pending_modules_.empty();
}

void RouterService::apply_pending_modules() {
  std::vector<policy::checkpoint::Module> modules;
  {
    std::lock_guard<std::mutex> lock(modules_mutex_);
    modules.swap(pending_modules_);
  }
  for (auto& m : modules) {
    const std::string where = fmt::format("streamed {} version {}", m.name, m.param_version);
    if (m.name == "router") {
      const int64_t outputs = policy::router_outputs(m.tensors);
      if (outputs > policy_.num_components()) {
        // New-component adaptation: held until the new components serve (try_grow).
        if (!pending_growth_ || pending_growth_->param_version < m.param_version) {
          logger()->info(
              "{} weighs {} components; switching once component(s) {}..{} serve "
              "version {} or newer",
              where, outputs, policy_.num_components(), outputs - 1, m.param_version);
          pending_growth_ = std::move(m);
        }
        continue;
      }
      if (pending_growth_ && pending_growth_->param_version < m.param_version) {
        logger()->info("{} has {} outputs again: dropping the held grown router version {}", where,
                       outputs, pending_growth_->param_version);
        pending_growth_.reset();
      }
    }
    try {
      // load_module checks names and shapes before it copies anything.
      policy_.inference_model().load_module(m.name, m.tensors, where);
      module_versions_[m.name] = m.param_version;
      {
        std::lock_guard<std::mutex> lock(modules_mutex_);
        assembler_.accepted(m.name, m.param_version);  // refused versions are not recorded
      }
      ++updates_applied_;
      logger()->info("now using {}", where);
    } catch (const std::exception& e) {
      std::lock_guard<std::mutex> lock(modules_mutex_);
      ++updates_rejected_;
      if (auto n = stream_log_.admit())
        logger()->warn("discarded {}: {}{}", where, e.what(), log::left_out(*n));
    }
  }
}

std::optional<std::vector<int64_t>> RouterService::growth_sources() const {
  if (!pending_growth_) return std::nullopt;
  const auto& m = *pending_growth_;
  const int64_t k = policy_.num_components();
  const int64_t outputs = policy::router_outputs(m.tensors);
  const auto hashes = architecture_hashes(policy_.config());
  // Each new index needs an alive actor serving the streamed version (or a newer one) whose
  // architecture one of ours has: that component becomes the new one's architecture source.
  std::vector<int64_t> sources;
  for (int64_t j = k; j < outputs; ++j) {
    auto c = registry_.serving(j);
    if (!c || c->parameter_version < m.param_version) return std::nullopt;
    auto src = std::find(hashes.begin(), hashes.end(), c->architecture_hash);
    if (src == hashes.end()) return std::nullopt;  // the registry warned about the architecture
    sources.push_back(src - hashes.begin());
  }
  return sources;
}

void RouterService::try_grow() {
  const auto sources = growth_sources();
  if (!sources) return;
  auto& m = *pending_growth_;
  const int64_t k = policy_.num_components();
  const int64_t outputs = policy::router_outputs(m.tensors);
  std::vector<std::string> actors;
  for (int64_t j = k; j < outputs; ++j) {
    const auto c = registry_.serving(j);
    actors.push_back(fmt::format("{} ({} version {})", j, c->actor_id, c->parameter_version));
  }
  const std::string where = fmt::format("streamed router version {}", m.param_version);
  try {
    policy_.grow_served(*sources, m.tensors, where);
    registry_.set_architecture_hashes(architecture_hashes(policy_.config()));
    module_versions_["router"] = m.param_version;
    {
      std::lock_guard<std::mutex> lock(modules_mutex_);
      assembler_.accepted("router", m.param_version);
    }
    ++updates_applied_;
    ++growths_;
    logger()->info("grew from {} to {} components with {}: component {}", k, outputs, where,
                   fmt::join(actors, ", "));
  } catch (const std::exception& e) {
    std::lock_guard<std::mutex> lock(modules_mutex_);
    ++updates_rejected_;
    if (auto n = stream_log_.admit())
      logger()->warn("discarded {}: {}{}", where, e.what(), log::left_out(*n));
  }
  pending_growth_.reset();
}

std::chrono::microseconds RouterService::budget_of(const Pending& p) const {
  return p.request.deadline_us > 0 ? std::chrono::microseconds(p.request.deadline_us)
                                   : std::chrono::microseconds(options_.request_deadline);
}

void RouterService::serve(std::vector<Pending>& batch) {
  std::vector<Flight> flights;
  for (auto& p : batch) flights.push_back(Flight{std::move(p)});
  batch.clear();
  try {
    torch::NoGradGuard no_grad;
    apply_pending_modules();
    try_grow();
    run_stream(flights);
  } catch (const std::exception& e) {
    // Never leave a request unanswered, whatever went wrong.
    logger()->error("batch {}: {}", batch_id_, e.what());
    for (auto& f : flights) reply_error(f.pending.request, tp::Status::kInternal, e.what());
    failed_ += flights.size();
  }
}

void RouterService::run_stream(std::vector<Flight>& flights) {
  requests_total_ += flights.size();
  admit(flights, 0);
  if (flights.empty()) return;
  // Taken first: a change while the stream is set up closes it to joins.
  const auto began = basis();
  const auto available = availability();
  if (!available) {
    const auto msg = fmt::format(
        "no live component: none of this router's {} components is announced as serving and "
        "alive",
        policy_.num_components());
    for (auto& f : flights) reply_error(f.pending.request, tp::Status::kUnavailable, msg);
    failed_ += flights.size();
    flights.clear();
    return;
  }
  ++batch_id_;
  score_->wait_until_ready(available->live, std::chrono::milliseconds(1000));
  score_->begin(batch_id_, {}, Clock::time_point::min(), available->live);
  join(flights, 0, *available);

  const auto& c = policy_.config();
  const int64_t steps = options_.steps > 0 ? options_.steps : c.scheduler().inference_steps();
  const bool ddpm = options_.ddpm || c.scheduler().kind() == pb::SchedulerConfig::DDPM;
  const auto& schedule = policy_.schedule();
  const auto ts = schedule.timesteps(steps);
  const int64_t ratio = schedule.train_steps() / steps;
  bool joining = options_.join_in_flight;
  // The step's inputs that change only when requests join or leave.
  bool changed = true;
  torch::Tensor cond;
  policy::ComponentPlan merged;
  std::vector<int64_t> row_of;  // first row of each flight
  while (!flights.empty()) {
    if (changed) {
      merged = merge(flights, row_of, cond);
      score_->retain(std::set<int64_t>(merged.components.begin(), merged.components.end()));
      changed = false;
    }
    std::vector<torch::Tensor> xs;
    std::vector<int64_t> timesteps;
    for (const auto& f : flights) {
      xs.push_back(f.x);
      timesteps.insert(timesteps.end(), f.parsed.rows, ts[f.step]);
    }
    const auto x = xs.size() == 1 ? xs[0] : torch::cat(xs);
    const auto eps = score_->compose_rows(x, timesteps, cond, merged);
    ++steps_;
    batch_sizes_.add(static_cast<double>(flights.size()));
    batch_max_ = std::max<uint64_t>(batch_max_, flights.size());
    const auto& lost = score_->lost_rows();
    for (size_t j = 0; j < flights.size(); ++j) {
      auto& f = flights[j];
      const int64_t rows = f.parsed.rows;
      for (int64_t r = row_of[j]; r < row_of[j] + rows; ++r) f.lost |= lost.count(r) > 0;
      const auto e = eps.narrow(0, row_of[j], rows);
      const int64_t t = ts[f.step], prev = t - ratio;
      if (!ddpm) {
        f.x = schedule.ddim_step(f.x, e, t, prev);
      } else {
        auto z = t > 0 ? torch::randn({rows, c.horizon(), c.action_dim()}, f.noise, torch::kFloat32)
                       : torch::Tensor();
        f.x = schedule.ddpm_step(f.x, e, t, prev, z);
      }
      ++f.step;
    }
    // Requests whose steps are done are answered, in arrival order.
    for (auto it = flights.begin(); it != flights.end();) {
      if (it->step < ts.size()) {
        ++it;
        continue;
      }
      reply(*it, *available);
      it = flights.erase(it);
      changed = true;
    }
    if (Clock::now() >= next_stats_) {
      publish_statistics();
      next_stats_ = Clock::now() + options_.stats_period;
    }
    joining = joining && may_join(began);
    if (!joining || static_cast<int>(flights.size()) >= options_.max_batch) continue;
    const size_t first = flights.size();
    {
      std::lock_guard<std::mutex> lock(queue_mutex_);
      while (!queue_.empty() && static_cast<int>(flights.size()) < options_.max_batch) {
        flights.push_back(Flight{std::move(queue_.front())});
        queue_.pop_front();
      }
    }
    if (flights.size() == first) continue;
    requests_total_ += flights.size() - first;
    admit(flights, first);
    if (flights.size() == first) continue;
    joined_ += flights.size() - first;
    join(flights, first, *available);
    changed = true;
  }
}

policy::ComponentPlan RouterService::merge(const std::vector<Flight>& flights,
                                           std::vector<int64_t>& row_of, torch::Tensor& cond) {
  std::vector<torch::Tensor> conds;
  std::set<int64_t> all;
  row_of.clear();
  int64_t rows = 0;
  for (const auto& f : flights) {
    conds.push_back(f.cond);
    all.insert(f.plan.components.begin(), f.plan.components.end());
    row_of.push_back(rows);
    rows += f.parsed.rows;
  }
  cond = conds.size() == 1 ? conds[0] : torch::cat(conds);
  policy::ComponentPlan merged;
  merged.components.assign(all.begin(), all.end());
  const size_t n = merged.components.size();
  std::vector<float> w(rows * n, 0.f);
  for (size_t j = 0; j < flights.size(); ++j) {
    const auto& own = flights[j].plan;
    const auto ow = own.weights.to(torch::kFloat32).contiguous();
    const float* src = ow.data_ptr<float>();
    for (size_t i = 0; i < own.components.size(); ++i) {
      const size_t pos =
          std::lower_bound(merged.components.begin(), merged.components.end(), own.components[i]) -
          merged.components.begin();
      for (int64_t r = 0; r < flights[j].parsed.rows; ++r) {
        w[(row_of[j] + r) * n + pos] = src[r * own.components.size() + i];
      }
    }
  }
  merged.weights = torch::from_blob(w.data(), {rows, static_cast<int64_t>(n)}).clone();
  return merged;
}

void RouterService::admit(std::vector<Flight>& flights, size_t first) {
  // Requests whose deadline passed while they were queued are answered without computing: their
  // client has stopped waiting, and computing them would only delay the others.
  const auto now = Clock::now();
  size_t kept = first;
  for (size_t j = first; j < flights.size(); ++j) {
    auto& p = flights[j].pending;
    if (deadline_of(p) <= now) {
      ++expired_;
      reply_error(
          p.request, tp::Status::kDeadlineExceeded,
          fmt::format(
              "deadline of {} us passed before it was served ({} us queued)", budget_of(p).count(),
              std::chrono::duration_cast<std::chrono::microseconds>(now - p.received).count()));
      continue;
    }
    try {
      flights[j].parsed = parse_request(p.request, policy_.config());
    } catch (const InputError& e) {
      ++bad_requests_;
      if (auto n = request_log_.admit())
        logger()->warn("request {} from {}: {}{}", p.request.request_id, p.request.client_id,
                       e.what(), log::left_out(*n));
      reply_error(p.request, tp::Status::kBadRequest, e.what());
      continue;
    }
    if (kept != j) flights[kept] = std::move(flights[j]);
    ++kept;
  }
  flights.resize(kept);
}

std::optional<RouterService::Availability> RouterService::availability() {
  const int64_t k = policy_.num_components();
  const auto live = registry_.live();
  if (live.empty()) return std::nullopt;
  Availability out;
  // Once per stream: quarantined() also releases components a new actor now serves.
  const auto& held_out = score_->quarantined();
  std::set<int64_t> up;
  for (const auto& l : live) {
    up.insert(l.index);
    out.live.push_back(l.index);
  }
  for (int64_t i = 0; i < k; ++i) {
    if (!up.count(i)) {
      out.mask.push_back(i);
    } else if (held_out.count(i)) {
      out.mask.push_back(i);
      out.quarantined.push_back(i);
    }
  }
  return out;
}

RouterService::StreamBasis RouterService::basis() {
  StreamBasis out;
  std::set<int64_t> up;
  for (const auto& l : registry_.live()) {
    out.serving.emplace_back(l.index, l.actor_id, registry_.announced_version(l.index));
    up.insert(l.index);
  }
  // quarantined() also releases components a new actor serves (the actor ids differ then).
  for (const auto& [c, actor] : score_->quarantined()) {
    if (up.count(c)) out.quarantined.push_back(c);
  }
  return out;
}

bool RouterService::may_join(const StreamBasis& began) {
  if (stopping_ || !score_->events().empty() || modules_pending()) return false;
  if (pending_growth_ && growth_sources()) return false;
  return basis() == began;
}

void RouterService::join(std::vector<Flight>& flights, size_t first,
                         const Availability& available) {
  // One conditioning and one router evaluation for the requests joining together.
  std::vector<torch::Tensor> low_dim, task_id, image;
  for (size_t j = first; j < flights.size(); ++j) {
    const auto& p = flights[j].parsed;
    low_dim.push_back(p.obs.low_dim);
    if (p.obs.task_id.defined()) task_id.push_back(p.obs.task_id);
    if (p.obs.image.defined()) image.push_back(p.obs.image);
  }
  policy::Observation obs;
  obs.low_dim = torch::cat(low_dim);
  if (!task_id.empty()) obs.task_id = torch::cat(task_id);
  if (!image.empty()) obs.image = torch::cat(image);
  const auto cond = policy_.encode(obs);
  const auto weights = policy_.route(cond);
  const bool softmax = policy_.inference_model().router()->softmax_mode();
  const auto& c = policy_.config();
  std::set<int64_t> asked;
  // The stream waits for actors until its most patient request's deadline: the most urgent
  // one's would let one client with a tiny budget cut every step short and fail the requests
  // batched with it. Each step still waits at most the step deadline.
  auto deadline = Clock::time_point::min();
  int64_t row = 0;
  for (size_t j = first; j < flights.size(); ++j) {
    auto& f = flights[j];
    const int64_t rows = f.parsed.rows;
    const auto w = weights.narrow(0, row, rows);
    const int64_t top_k = f.pending.request.top_k;
    f.plan = policy::plan_components(w, top_k, available.mask, softmax);
    f.ideal = policy::plan_components(w, top_k, {}, softmax).components;
    f.cond = cond.narrow(0, row, rows);
    f.noise = at::make_generator<at::CPUGeneratorImpl>(f.pending.request.seed);
    f.x = torch::randn({rows, c.horizon(), c.action_dim()}, f.noise, torch::kFloat32);
    asked.insert(f.plan.components.begin(), f.plan.components.end());
    deadline = std::max(deadline, deadline_of(f.pending));
    row += rows;
  }
  score_->extend(std::vector<int64_t>(asked.begin(), asked.end()), deadline);
}

void RouterService::reply(const Flight& f, const Availability& available) {
  const auto done = Clock::now();
  const auto& c = policy_.config();
  const int64_t k = policy_.num_components();
  const bool softmax = policy_.inference_model().router()->softmax_mode();
  const auto& versions = score_->versions();
  const auto& req = f.pending.request;
  const auto& own = f.plan;
  const int64_t rows = f.parsed.rows;
  std::string why;
  for (const auto& e : score_->events()) why += (why.empty() ? "" : "; ") + e;
  if (f.lost) {
    reply_error(
        req,
        done > deadline_of(f.pending) ? tp::Status::kDeadlineExceeded : tp::Status::kUnavailable,
        fmt::format("every component of the request's plan [{}] stopped answering: {}",
                    fmt::join(own.components, ","), why));
    ++failed_;
    return;
  }
  const auto actions = policy_.inference_model().normaliser().action.unnormalise(f.x).contiguous();
  tp::ActionReply reply;
  reply.client_id = req.client_id;
  reply.request_id = req.request_id;
  reply.sent_time_ns = req.sent_time_ns;
  reply.actions.assign(actions.data_ptr<float>(), actions.data_ptr<float>() + actions.numel());
  if (f.parsed.batched) reply.action_dims.push_back(static_cast<uint32_t>(rows));
  reply.action_dims.push_back(static_cast<uint32_t>(c.horizon()));
  reply.action_dims.push_back(static_cast<uint32_t>(c.action_dim()));
  reply.execute_from = static_cast<uint32_t>(c.n_obs_steps() - 1);
  reply.execute_count = static_cast<uint32_t>(c.n_action_steps());
  // Weights as applied at the end: the plan's, over the components that answered throughout.
  std::vector<float> used(own.components.size(), 0.f);
  for (size_t i = 0; i < own.components.size(); ++i) {
    const int64_t comp = own.components[i];
    if (versions.count(comp)) {
      used[i] = 1.f;
      reply.components_used.push_back(static_cast<uint32_t>(comp));
      reply.parameter_versions.push_back(versions.at(comp));
    }
  }
  auto w = own.weights * torch::tensor(used).unsqueeze(0);
  if (softmax) w = w / w.sum(1, true);
  auto full = torch::zeros({rows, k})
                  .index_copy(1, torch::tensor(own.components, torch::kInt64), w)
                  .contiguous();
  reply.weights.assign(full.data_ptr<float>(), full.data_ptr<float>() + full.numel());
  const std::vector<int64_t> got(reply.components_used.begin(), reply.components_used.end());
  reply.degraded = got != f.ideal;
  if (reply.degraded) {
    if (why.empty()) {
      why = available.quarantined.empty()
                ? fmt::format("components [{}] not live", fmt::join(available.mask, ","))
                : fmt::format(
                      "components [{}] not live or quarantined ([{}] missed a step deadline; "
                      "probed every batch)",
                      fmt::join(available.mask, ","), fmt::join(available.quarantined, ","));
    }
    reply.error = why;
    ++degraded_;
  }
  ++ok_;
  latency_us_.add(
      std::chrono::duration<double, std::micro>(Clock::now() - f.pending.received).count());
  replies_.write(reply);
}

void RouterService::publish_statistics() {
  tp::Statistics s;
  s.source_id = id_;
  s.time_ns = now_ns();
  auto add = [&](const std::string& name, double v) {
    s.names.push_back(name);
    s.values.push_back(v);
  };
  const auto& d = score_->drops();
  size_t queued = 0;
  {
    std::lock_guard<std::mutex> lock(queue_mutex_);
    queued = queue_.size();
  }
  add("requests", static_cast<double>(requests_total_));
  add("replies_ok", static_cast<double>(ok_));
  add("degraded", static_cast<double>(degraded_));
  add("failed", static_cast<double>(failed_));
  add("bad_requests", static_cast<double>(bad_requests_));
  add("expired_requests", static_cast<double>(expired_));
  add("refused_queue_full", static_cast<double>(refused_queue_full_.load()));
  add("refused_bad_id", static_cast<double>(refused_bad_id_.load()));
  add("batches", static_cast<double>(batch_id_));
  add("steps", static_cast<double>(steps_));
  add("joined_in_flight", static_cast<double>(joined_));
  add("batch_size_p50", batch_sizes_.percentile(0.5));
  add("batch_size_max", static_cast<double>(batch_max_));
  add("queue_depth", static_cast<double>(queued));
  add("latency_p50_us", latency_us_.percentile(0.5));
  add("latency_p90_us", latency_us_.percentile(0.9));
  add("latency_p99_us", latency_us_.percentile(0.99));
  add("step_p50_us", score_->step_times().percentile(0.5));
  add("step_p90_us", score_->step_times().percentile(0.9));
  add("live_components", static_cast<double>(registry_.live().size()));
  add("announcements_refused", static_cast<double>(registry_.refused()));
  add("num_components", static_cast<double>(policy_.num_components()));
  add("growths", static_cast<double>(growths_));
  add("pending_growth",
      pending_growth_ ? double(policy::router_outputs(pending_growth_->tensors)) : 0.0);
  add("drops_wrong_length", static_cast<double>(d.wrong_length));
  add("drops_non_finite", static_cast<double>(d.non_finite));
  add("drops_unknown_component", static_cast<double>(d.unknown_component));
  add("drops_stale_version", static_cast<double>(d.stale_version));
  add("drops_error_status", static_cast<double>(d.error_status));
  add("drops_late", static_cast<double>(d.late));
  add("drops_duplicate", static_cast<double>(d.duplicate));
  add("drops_total", static_cast<double>(d.total()));
  add("mailbox_overflowed", static_cast<double>(mailbox_.overflowed()));
  add("replies_for_other_routers", static_cast<double>(mailbox_.for_other_routers()));
  add("missed_deadlines", static_cast<double>(d.missed_deadline));
  add("quarantined", static_cast<double>(score_->quarantined().size()));
  add("probe_replies", static_cast<double>(d.probe_replies));
  for (auto& [comp, times] : score_->reply_times()) {
    add(fmt::format("component.{}.reply_p50_us", comp), times.percentile(0.5));
    add(fmt::format("component.{}.reply_p90_us", comp), times.percentile(0.9));
    add(fmt::format("component.{}.replies", comp), static_cast<double>(times.count()));
  }
  add("encoder_version", static_cast<double>(module_versions_["encoder"]));
  add("router_version", static_cast<double>(module_versions_["router"]));
  add("updates_applied", static_cast<double>(updates_applied_));
  {
    std::lock_guard<std::mutex> lock(modules_mutex_);
    add("updates_rejected", static_cast<double>(updates_rejected_));
  }
  add("peak_rss_mb", static_cast<double>(process::peak_rss_bytes()) / (1 << 20));
  add("rss_mb", static_cast<double>(process::current_rss_bytes()) / (1 << 20));
  statistics_.write(s);
}

}  // namespace fdp::router
