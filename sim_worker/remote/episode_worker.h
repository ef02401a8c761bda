#pragma once
// `fdp_sim worker`: a long-lived simulation worker for distributed evaluation. It runs the
// episodes an evaluation coordinator (fdp_ctl eval) sends it as EpisodeRequests addressed to
// its id, with actions from the router service (RouterPolicy), and answers each with one
// EpisodeResult carrying the request's eval id, index and attempt. A heartbeat (Statistics,
// source id = the worker id, every period) tells coordinators it is alive and how busy it is:
// "busy", "queued", "episodes_done", "episodes_failed", "peak_rss_mb".
// An episode that cannot run (unknown task, no router, a film too large to hold, more than
// kMaxQueued waiting) is answered with `error` set; the worker keeps serving.
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <deque>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <thread>

#include "common/log_limit.h"
#include "sim_worker/remote/router_policy.h"
#include "sim_worker/renderer.h"
#include "transport/participant.h"

namespace fdp::sim {
class Env;
class Task;
}  // namespace fdp::sim

namespace fdp::sim::remote {

struct EpisodeWorkerOptions {
  RouterPolicyOptions policy;  // top_k comes from each request
  std::chrono::milliseconds heartbeat{1000};
  std::string tasks_dir;  // "" = the shipped task suite
  // > 0: every observation is rendered at width x height from `camera` ("": the task's) and
  // sent with the request (image policies).
  int width = 0, height = 0;
  std::string camera;
};

class EpisodeWorker {
 public:
  EpisodeWorker(std::shared_ptr<transport::Participant> participant, EpisodeWorkerOptions options);
  ~EpisodeWorker();
  EpisodeWorker(const EpisodeWorker&) = delete;
  EpisodeWorker& operator=(const EpisodeWorker&) = delete;

  const std::string& id() const { return id_; }
  // Runs queued episodes for up to `timeout` (returns after an episode, or when idle that long).
  void serve_for(std::chrono::milliseconds timeout);

 private:
  void on_request(const transport::EpisodeRequest& r);
  // Answers `r` at once with an error result (counted as failed) instead of running it.
  void refuse(const transport::EpisodeRequest& r, std::string why);
  transport::EpisodeResult run(const transport::EpisodeRequest& r);
  void heartbeat_loop();

  EpisodeWorkerOptions options_;
  std::string id_;
  std::shared_ptr<transport::Participant> participant_;
  std::shared_ptr<RouterLink> link_;
  transport::Writer<transport::Statistics> statistics_;
  transport::Reader<transport::EpisodeRequest> requests_;

  static constexpr size_t kMaxQueued = 8;  // beyond: answered at once with an error
  std::mutex mu_;
  std::condition_variable cv_;
  std::deque<transport::EpisodeRequest> queue_;
  bool busy_ = false;
  uint64_t done_ = 0, failed_ = 0;
  log::Limit refusal_log_;  // refused requests: a peer can send them at will
  std::map<std::string, std::shared_ptr<const Task>> tasks_;  // serving thread only
  std::map<std::string, std::unique_ptr<Env>> envs_;          // serving thread only
  // Per task, bound to its model (so declared after tasks_: destroyed before it).
  std::map<std::string, std::unique_ptr<Renderer>> renderers_;  // serving thread only

  std::atomic<bool> stopping_{false};
  std::thread heartbeat_;
};

}  // namespace fdp::sim::remote
