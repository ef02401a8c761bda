#include "sim_worker/remote/episode_worker.h"

#include "common/error.h"
#include "common/log.h"
#include "common/process_info.h"
#include "sim_worker/collect.h"
#include "sim_worker/env.h"
#include "sim_worker/runner.h"
#include "sim_worker/suite.h"
#include "sim_worker/task.h"
#include "sim_worker/video.h"

namespace fdp::sim::remote {
namespace tp = fdp::transport;
namespace {
auto logger() { return log::get("sim"); }

constexpr size_t kMaxFilmFrameBytes = size_t(512) << 20;

// The episode's result keeps its outcome when its film cannot be sent: the coordinator reports
// the missing film.
void attach_film(tp::EpisodeResult& m, const std::vector<uint8_t>& frames, int width, int height) {
  try {
    auto bytes = encode_video(frames, width, height, film_fps());
    if (bytes.size() > tp::kMaxEpisodeVideoBytes)
      fail("{} bytes, over the limit of {}", bytes.size(), tp::kMaxEpisodeVideoBytes);
    m.video = std::move(bytes);
  } catch (const std::exception& e) {
    logger()->warn("episode {} ({} seed {}): no film sent: {}", m.episode_index, m.task_name,
                   m.seed, e.what());
  }
}
}  // namespace

EpisodeWorker::EpisodeWorker(std::shared_ptr<tp::Participant> participant,
                             EpisodeWorkerOptions options)
    : options_(std::move(options)),
      id_(process::make_id("sim")),
      participant_(std::move(participant)),
      link_(std::make_shared<RouterLink>(participant_, id_)) {
  statistics_ = participant_->create_writer<tp::Statistics>();
  tp::ReaderCallbacks<tp::EpisodeRequest> cb;
  cb.on_data = [this](const tp::EpisodeRequest& r, const tp::SampleInfo& info) {
    if (info.valid_data) on_request(r);
  };
  requests_ = participant_->create_reader<tp::EpisodeRequest>(cb);
  heartbeat_ = std::thread([this] { heartbeat_loop(); });
  logger()->info("{} waiting for episodes on domain {}", id_, participant_->domain());
}

EpisodeWorker::~EpisodeWorker() {
  stopping_ = true;
  cv_.notify_all();
  if (heartbeat_.joinable()) heartbeat_.join();
}

void EpisodeWorker::on_request(const tp::EpisodeRequest& r) {
  if (r.worker_id != id_) return;
  // Queued requests are kept whole: an oversized evaluation id is refused before.
  if (auto why = tp::id_problem("eval_id", r.eval_id); !why.empty()) {
    refuse(r, why);
    return;
  }
  {
    std::lock_guard<std::mutex> lock(mu_);
    if (queue_.size() < kMaxQueued) {
      queue_.push_back(r);
      cv_.notify_all();
      return;
    }
  }
  // A coordinator sends one episode at a time (and may repeat one it thinks lost): more than
  // kMaxQueued waiting is a flood. Answered at once, so the sender can place it elsewhere.
  refuse(r, fmt::format("worker {} already has {} episodes queued; refused", id_, kMaxQueued));
}

void EpisodeWorker::refuse(const tp::EpisodeRequest& r, std::string why) {
  {
    std::lock_guard<std::mutex> lock(mu_);
    ++failed_;
  }
  tp::EpisodeResult m;
  m.worker_id = id_;
  m.eval_id = r.eval_id.substr(0, tp::kMaxIdBytes);
  m.episode_index = r.episode_index;
  m.attempt = r.attempt;
  m.task_name = r.task_name.substr(0, 64);
  m.seed = r.seed;
  m.policy = "router";
  m.error = std::move(why);
  if (auto n = refusal_log_.admit())
    logger()->warn("{}: {} episode {}: {}{}", id_, m.eval_id.substr(0, 64), r.episode_index,
                   m.error, log::left_out(*n));
  link_->publish(m);
}

void EpisodeWorker::serve_for(std::chrono::milliseconds timeout) {
  tp::EpisodeRequest r;
  {
    std::unique_lock<std::mutex> lock(mu_);
    if (!cv_.wait_for(lock, timeout, [&] { return !queue_.empty() || stopping_.load(); })) return;
    if (queue_.empty()) return;
    r = queue_.front();
    queue_.pop_front();
    busy_ = true;
  }
  auto result = run(r);
  link_->publish(result);
  std::lock_guard<std::mutex> lock(mu_);
  busy_ = false;
  ++(result.error.empty() ? done_ : failed_);
}

tp::EpisodeResult EpisodeWorker::run(const tp::EpisodeRequest& r) {
  tp::EpisodeResult m;
  m.worker_id = id_;
  m.eval_id = r.eval_id;
  m.episode_index = r.episode_index;
  m.attempt = r.attempt;
  m.task_name = r.task_name;
  m.seed = r.seed;
  m.policy = "router";
  try {
    link_->wait_for_router(options_.policy.wait_router);  // once; fails without a router
    // Cached only once loaded: a peer's unknown names leave nothing behind.
    auto found = tasks_.find(r.task_name);
    if (found == tasks_.end()) {
      found = tasks_.emplace(r.task_name, load_named_task(r.task_name, options_.tasks_dir)).first;
    }
    const auto& task = found->second;
    auto& env = envs_[r.task_name];
    if (!env) env = std::make_unique<Env>(task);
    auto po = options_.policy;
    po.top_k = r.top_k;
    RouterPolicy policy(link_, po);
    EpisodeOptions eo;
    eo.seed = r.seed;
    eo.steps_after_success = BatchOptions{}.steps_after_success;  // as fdp_sim eval runs them
    if (options_.width > 0) {
      auto& renderer = renderers_[r.task_name];
      if (!renderer)
        renderer = std::make_unique<Renderer>(task->model(), options_.width, options_.height);
      eo.renderer = renderer.get();
      eo.camera_id = task->camera(options_.camera);
    }
    // A film for the coordinator, from the task's own camera at the size it asked for.
    std::vector<uint8_t> frames;
    std::unique_ptr<Renderer> film;
    if (r.video_width > 0 || r.video_height > 0) {
      if (!tp::film_size_ok(r.video_width, r.video_height))
        fail("video size {}x{}: each side must be in 1..{}", r.video_width, r.video_height,
             tp::kMaxEpisodeVideoSide);
      // The raw frames are held until the episode ends: bounded before anything is rendered.
      const size_t frames_bytes =
          size_t(r.video_width) * r.video_height * 3 * (static_cast<size_t>(task->max_steps()) + 1);
      if (frames_bytes > kMaxFilmFrameBytes)
        fail("video size {}x{}: {} steps of frames take {} MiB, over the {} MiB a worker holds",
             r.video_width, r.video_height, task->max_steps() + 1, frames_bytes >> 20,
             kMaxFilmFrameBytes >> 20);
      film = std::make_unique<Renderer>(task->model(), int(r.video_width), int(r.video_height));
      eo.video = film.get();
      eo.video_camera_id = task->camera("");
      eo.video_frames = &frames;
    }
    const auto res = run_episode(*env, policy, eo);
    if (film) attach_film(m, frames, int(r.video_width), int(r.video_height));
    m.task_id = static_cast<uint32_t>(res.task_id);
    m.success = res.success;
    m.steps = static_cast<uint32_t>(res.success ? res.first_success_step : res.length);
    m.total_reward = static_cast<float>(res.total_reward);
    m.duration_s = static_cast<float>(res.wall_seconds);
    logger()->info("{}: {} episode {} ({} seed {}, attempt {}): {} in {} steps", id_, r.eval_id,
                   r.episode_index, r.task_name, r.seed, r.attempt,
                   res.success ? "success" : "failure", res.length);
  } catch (const std::exception& e) {
    m.error = e.what();
    logger()->warn("{}: {} episode {} ({}): {}", id_, r.eval_id, r.episode_index, r.task_name,
                   e.what());
  }
  return m;
}

void EpisodeWorker::heartbeat_loop() {
  auto next = std::chrono::steady_clock::now();
  while (!stopping_) {
    tp::Statistics s;
    s.source_id = id_;
    s.time_ns = std::chrono::duration_cast<std::chrono::nanoseconds>(
                    std::chrono::system_clock::now().time_since_epoch())
                    .count();
    {
      std::lock_guard<std::mutex> lock(mu_);
      s.names = {"busy", "queued", "episodes_done", "episodes_failed", "peak_rss_mb"};
      s.values = {busy_ ? 1.0 : 0.0, double(queue_.size()), double(done_), double(failed_),
                  process::peak_rss_bytes() / 1048576.0};
    }
    statistics_.write(s);
    next += options_.heartbeat;
    std::unique_lock<std::mutex> lock(mu_);
    cv_.wait_until(lock, next, [&] { return stopping_.load(); });
  }
}

}  // namespace fdp::sim::remote
