#include "tests/graph/graph_harness.h"

#include <signal.h>

#include <algorithm>
#include <random>
#include <thread>

#include "common/error.h"
#include "policy/config.h"
#include "policy/policy.h"

namespace fdp::testing {

void write_test_checkpoint(const std::string& path, int64_t components, uint64_t seed,
                           int64_t width, int64_t image_side) {
  auto config = policy::default_low_dim_config(22, 4, components);
  for (auto& c : *config.mutable_components()) c.mutable_mlp()->set_width(width);
  if (image_side > 0) {
    auto* im = config.mutable_encoder()->mutable_image();
    im->set_height(static_cast<int>(image_side));
    im->set_width(static_cast<int>(image_side));
    im->set_crop_height(static_cast<int>(image_side) - 2);
    im->set_crop_width(static_cast<int>(image_side) - 2);
    im->add_conv_channels(8);
    im->add_conv_channels(8);
    im->set_keypoints(4);
    im->set_feature_dim(8);
  }
  write_checkpoint_from_config(path, config, seed);
}

void write_checkpoint_from_config(const std::string& path, pb::PolicyConfig config, uint64_t seed) {
  config.mutable_train()->set_seed(seed);
  auto p = policy::Policy::from_config(config);
  torch::manual_seed(seed);
  const int64_t n = 256, d = config.obs_dim();
  auto obs = torch::randn({n, d}) * 2 + 0.5;
  auto actions = torch::rand({n, config.action_dim()}) * 3 - 1;
  p.fit_normaliser(obs, actions);
  for (int i = 0; i < 3; ++i) {
    policy::TrainBatch b;
    b.obs.low_dim = torch::randn({32, config.n_obs_steps(), d});
    b.actions = torch::rand({32, config.horizon(), config.action_dim()}) * 3 - 1;
    if (config.encoder().has_image()) {
      const auto& im = config.encoder().image();
      b.obs.image =
          torch::randint(256, {32, config.n_obs_steps(), 3, im.crop_height(), im.crop_width()})
              .to(torch::kUInt8);
    }
    if (config.encoder().low_dim().num_tasks() > 0)
      b.obs.task_id = torch::zeros({32}, torch::kInt64);
    p.train_step(b);
  }
  p.save(path);
}

std::vector<float> random_observation(uint64_t seed) {
  std::mt19937_64 gen(seed);
  std::normal_distribution<float> d(0.3f, 1.5f);
  std::vector<float> v(2 * 22);
  for (auto& x : v) x = d(gen);
  return v;
}

Graph::Graph(GraphBinaries bin, GraphPlace place, std::string checkpoint, std::string secure_dir)
    : bin_(std::move(bin)),
      place_(std::move(place)),
      checkpoint_(std::move(checkpoint)),
      secure_dir_(std::move(secure_dir)) {}

Graph::~Graph() { stop_all(); }

std::vector<std::string> Graph::common_args(tp::Vendor v) const {
  std::vector<std::string> args = {"--checkpoint",   checkpoint_,  "--dds",
                                   tp::to_string(v), "--domain",   std::to_string(place_.domain),
                                   "--topic-prefix", place_.prefix};
  if (!secure_dir_.empty()) args.insert(args.end(), {"--secure", secure_dir_});
  if (place_.fastdds_shm && v == tp::Vendor::kFastDds) args.push_back("--dds-shm");
  return args;
}

void Graph::start(int actors, std::vector<std::string> router_extra) {
  start_router(std::move(router_extra));
  for (int i = 0; i < actors; ++i) start_actor(i);
}

void Graph::start_router(std::vector<std::string> extra) {
  std::vector<std::string> argv = {bin_.router};
  for (auto& a : common_args(place_.router_vendor)) argv.push_back(a);
  argv.insert(argv.end(), {"--stats-period-ms", "200"});
  for (auto& a : extra) argv.push_back(a);
  router_ = std::make_unique<ChildProcess>(argv);
}

void Graph::start_actor(int64_t component, std::vector<std::string> extra) {
  std::vector<std::string> argv = {bin_.actor};
  for (auto& a : common_args(place_.actor_vendor)) argv.push_back(a);
  argv.insert(argv.end(), {"--component", std::to_string(component)});
  for (auto& a : extra) argv.push_back(a);
  actors_[component] = std::make_unique<ChildProcess>(argv);
}

ChildProcess* Graph::actor(int64_t component) {
  auto it = actors_.find(component);
  return it == actors_.end() ? nullptr : it->second.get();
}

void Graph::kill_actor(int64_t component, int signal) {
  auto* a = actor(component);
  FDP_ASSERT(a, "no actor {}", component);
  a->kill(signal);
  a->wait(std::chrono::seconds(10));
  actors_.erase(component);
}

void Graph::stop_router() {
  if (!router_) return;
  router_->kill(SIGTERM);
  router_->wait(std::chrono::seconds(10));
  router_.reset();
}

void Graph::stop_all() {
  for (auto& [i, a] : actors_) a->kill(SIGTERM);
  if (router_) router_->kill(SIGTERM);
  for (auto& [i, a] : actors_) a->wait(std::chrono::seconds(10));
  if (router_) router_->wait(std::chrono::seconds(10));
  actors_.clear();
  router_.reset();
}

std::shared_ptr<tp::Participant> graph_participant(tp::Vendor vendor, const GraphPlace& place,
                                                   const std::string& secure_dir,
                                                   const std::string& role) {
  tp::ParticipantOptions o;
  o.name = role.empty() ? "graph-test" : "graph-test-" + role;
  o.topic_prefix = place.prefix;
  o.security_dir = secure_dir;
  o.security_role = role;
  o.fastdds_shared_memory = place.fastdds_shm && vendor == tp::Vendor::kFastDds;
  return tp::make_participant(vendor, place.domain, o);
}

GraphClient::GraphClient(tp::Vendor vendor, int domain, const std::string& prefix,
                         const std::string& client_id, const std::string& secure_dir,
                         bool shared_memory)
    : client_id_(client_id) {
  tp::ParticipantOptions o;
  o.name = client_id;
  o.fastdds_shared_memory = shared_memory && vendor == tp::Vendor::kFastDds;
  o.topic_prefix = prefix;
  o.security_dir = secure_dir;
  o.security_role = "sim";
  participant_ = tp::make_participant(vendor, domain, o);
  requests_ = participant_->create_writer<tp::ActionRequest>();
  tp::ReaderCallbacks<tp::ActionReply> rcb;
  rcb.on_data = [this](const tp::ActionReply& r, const tp::SampleInfo& info) {
    if (!info.valid_data || r.client_id != client_id_) return;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      replies_[r.request_id] = r;
    }
    cv_.notify_all();
  };
  replies_reader_ = participant_->create_reader<tp::ActionReply>(rcb);
  tp::ReaderCallbacks<tp::Statistics> scb;
  scb.on_data = [this](const tp::Statistics& s, const tp::SampleInfo& info) {
    if (!info.valid_data) return;
    std::map<std::string, double> m;
    for (size_t i = 0; i < s.names.size() && i < s.values.size(); ++i) m[s.names[i]] = s.values[i];
    m["time_s"] = static_cast<double>(s.time_ns) * 1e-9;  // when the source published them
    {
      std::lock_guard<std::mutex> lock(mutex_);
      stats_[s.source_id] = std::move(m);
    }
    cv_.notify_all();
  };
  stats_reader_ = participant_->create_reader<tp::Statistics>(scb);
}

GraphClient::~GraphClient() {
  // Members go in reverse order, so the mutex and maps would be destroyed while the readers
  // could still deliver (statistics arrive every second): a callback then locked a destroyed
  // mutex. Seen as a test process hanging at its end under load.
  stats_reader_ = {};
  replies_reader_ = {};
  requests_ = {};
  participant_.reset();
}

uint64_t GraphClient::send(const tp::ActionRequest& request) {
  tp::ActionRequest r = request;
  r.client_id = client_id_;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    r.request_id = next_id_++;
  }
  r.sent_time_ns = std::chrono::duration_cast<std::chrono::nanoseconds>(
                       std::chrono::system_clock::now().time_since_epoch())
                       .count();
  requests_.write(r);
  return r.request_id;
}

std::optional<tp::ActionReply> GraphClient::wait_reply(uint64_t request_id,
                                                       std::chrono::milliseconds timeout) {
  std::unique_lock<std::mutex> lock(mutex_);
  if (!cv_.wait_for(lock, timeout, [&] { return replies_.count(request_id) > 0; }))
    return std::nullopt;
  auto r = replies_.at(request_id);
  replies_.erase(request_id);
  return r;
}

std::optional<tp::ActionReply> GraphClient::act(const std::vector<float>& observation,
                                                std::vector<uint32_t> dims, uint64_t seed,
                                                uint32_t top_k, uint32_t task_id,
                                                std::chrono::milliseconds timeout) {
  tp::ActionRequest r;
  r.observation = observation;
  r.observation_dims = std::move(dims);
  r.seed = seed;
  r.top_k = top_k;
  r.task_id = task_id;
  return wait_reply(send(r), timeout);
}

std::optional<std::map<std::string, double>> GraphClient::stats(const std::string& source_prefix) {
  std::lock_guard<std::mutex> lock(mutex_);
  for (const auto& [source, m] : stats_) {
    if (source.rfind(source_prefix, 0) == 0) return m;
  }
  return std::nullopt;
}

void GraphClient::forget_stats() {
  std::lock_guard<std::mutex> lock(mutex_);
  stats_.clear();
}

bool GraphClient::wait_round_trip(std::chrono::milliseconds timeout) {
  using Clock = std::chrono::steady_clock;
  const auto deadline = Clock::now() + timeout;
  auto left = [&] {
    return std::max(std::chrono::milliseconds(0),
                    std::chrono::duration_cast<std::chrono::milliseconds>(deadline - Clock::now()));
  };
  if (!requests_.wait_for_matched(1, left()) || !replies_reader_.wait_for_matched(1, left()))
    return false;
  while (Clock::now() < deadline) {
    tp::ActionRequest probe;  // no observation: a bad request, answered before any scoring
    const auto id = send(probe);
    if (wait_reply(id, std::min(std::chrono::milliseconds(500), left()))) return true;
  }
  return false;
}

bool GraphClient::wait_live(int n, std::chrono::milliseconds timeout) {
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  if (!wait_round_trip(timeout)) return false;
  std::unique_lock<std::mutex> lock(mutex_);
  return cv_.wait_until(lock, deadline, [&] {
    for (const auto& [source, m] : stats_) {
      auto it = m.find("live_components");
      if (source.rfind("router", 0) == 0 && it != m.end() && it->second == n) return true;
    }
    return false;
  });
}

std::optional<std::map<std::string, double>> GraphClient::wait_stats(
    const std::string& source_prefix,
    const std::function<bool(const std::map<std::string, double>&)>& pred,
    std::chrono::milliseconds timeout) {
  std::unique_lock<std::mutex> lock(mutex_);
  std::optional<std::map<std::string, double>> last;
  auto find = [&] {
    for (const auto& [source, m] : stats_) {
      if (source.rfind(source_prefix, 0) != 0) continue;
      last = m;
      if (pred(m)) return true;
    }
    return false;
  };
  cv_.wait_for(lock, timeout, find);
  return last;
}

RequestStream::RequestStream(GraphClient& client) : client_(client) {
  worker_ = std::thread([this] {
    uint64_t n = 0;
    while (!stop_) {
      Record r;
      r.sent = std::chrono::steady_clock::now();
      auto reply = client_.act(random_observation(n), {2, 22}, n, 0, 0, std::chrono::seconds(15));
      r.answered = std::chrono::steady_clock::now();
      if (reply) {
        r.ok = reply->status == tp::Status::kOk;
        r.degraded = reply->degraded;
        r.used = reply->components_used.size();
        r.components = reply->components_used;
        r.versions = reply->parameter_versions;
        r.error = reply->error;
      } else {
        r.error = "unanswered within 15 s";
      }
      std::lock_guard<std::mutex> lock(mutex_);
      records_.push_back(std::move(r));
      ++n;
    }
  });
}

RequestStream::~RequestStream() { finish(); }

void RequestStream::finish() {
  stop_ = true;
  if (worker_.joinable()) worker_.join();
}

std::vector<RequestStream::Record> RequestStream::snapshot() {
  std::lock_guard<std::mutex> lock(mutex_);
  return records_;
}

bool RequestStream::wait_for(const std::function<bool(const std::vector<Record>&)>& pred,
                             std::chrono::milliseconds timeout) {
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  while (true) {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      if (pred(records_)) return true;
    }
    if (std::chrono::steady_clock::now() >= deadline) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
}

bool GraphClient::wait_router(std::chrono::milliseconds timeout) {
  return wait_round_trip(timeout);
}

}  // namespace fdp::testing
