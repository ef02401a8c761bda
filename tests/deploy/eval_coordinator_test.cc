// fdp_ctl eval's coordinator (deploy/ctl/eval_coordinator.h) over real DDS against scripted
// simulation workers in this process: heartbeats on fdp_statistics, episodes on
// fdp_episode_request / fdp_episode_result, as `fdp_sim worker` speaks them. One seed crashes
// whichever worker runs it (the worker stops, a restarted one with a new id appears, as under
// fdp_launch): the coordinator gives that episode up after max_attempts with the reason, counts
// the others once, and returns. Domain 210.
#include <gtest/gtest.h>
#include <unistd.h>

#include <atomic>
#include <mutex>
#include <thread>

#include "deploy/ctl/eval_coordinator.h"
#include "deploy/ctl/graph_monitor.h"
#include "transport/participant.h"

namespace fdp::testing {
namespace {

namespace tp = fdp::transport;
using namespace std::chrono_literals;

// Workers that answer every episode at once, except `crashing_seed`: the worker that gets it
// dies (no answer, no more heartbeats) and a new worker takes its place.
class ScriptedWorkers {
 public:
  ScriptedWorkers(std::shared_ptr<tp::Participant> p, uint64_t crashing_seed)
      : participant_(std::move(p)), crashing_seed_(crashing_seed) {
    stats_ = participant_->create_writer<tp::Statistics>();
    results_ = participant_->create_writer<tp::EpisodeResult>();
    tp::ReaderCallbacks<tp::EpisodeRequest> cb;
    cb.on_data = [this](const tp::EpisodeRequest& r, const tp::SampleInfo& info) {
      if (!info.valid_data) return;
      std::lock_guard<std::mutex> lock(mutex_);
      if (r.worker_id != id_) return;
      if (r.seed == crashing_seed_) {
        ++crashes_;
        id_ = fmt::format("sim-scripted-{}-{}", getpid(), crashes_);  // the restarted worker
        return;
      }
      tp::EpisodeResult res;
      res.worker_id = id_;
      res.episode_index = r.episode_index;
      res.task_name = r.task_name;
      res.seed = r.seed;
      res.success = true;
      res.steps = 7;
      res.policy = "scripted";
      res.eval_id = r.eval_id;
      res.attempt = r.attempt;
      results_.write(res);
    };
    requests_ = participant_->create_reader<tp::EpisodeRequest>(cb);
    heartbeat_ = std::thread([this] {
      while (!stop_) {
        tp::Statistics s;
        {
          std::lock_guard<std::mutex> lock(mutex_);
          s.source_id = id_;
        }
        s.names = {"episodes_done", "busy", "queued"};
        s.values = {0, 0, 0};
        stats_.write(s);
        std::this_thread::sleep_for(100ms);
      }
    });
  }
  ~ScriptedWorkers() {
    stop_ = true;
    heartbeat_.join();
  }
  int crashes() {
    std::lock_guard<std::mutex> lock(mutex_);
    return crashes_;
  }

 private:
  std::shared_ptr<tp::Participant> participant_;
  uint64_t crashing_seed_;
  std::mutex mutex_;
  std::string id_ = fmt::format("sim-scripted-{}-0", getpid());
  int crashes_ = 0;
  tp::Writer<tp::Statistics> stats_;
  tp::Writer<tp::EpisodeResult> results_;
  tp::Reader<tp::EpisodeRequest> requests_;
  std::atomic<bool> stop_{false};
  std::thread heartbeat_;
};

TEST(ctl_eval, AnEpisodeThatKeepsKillingItsWorkerIsGivenUpWithItsReason) {
  const int domain = 210;
  tp::ParticipantOptions o;
  o.topic_prefix = fmt::format("ce{}_", getpid());
  o.name = "scripted-workers";
  ScriptedWorkers workers(tp::make_participant(tp::Vendor::kCycloneDds, domain, o), 101);
  o.name = "ctl";
  ctl::GraphMonitor monitor(tp::make_participant(tp::Vendor::kCycloneDds, domain, o));
  ctl::EvalPlan plan;
  plan.tasks = {"reach"};
  plan.episodes = 3;
  plan.seed = 100;  // episodes with seeds 100, 101 (crashes its worker), 102
  ctl::EvalSettings settings;
  settings.worker_timeout = 600ms;
  settings.max_attempts = 3;
  const auto outcome = ctl::run_evaluation(monitor, plan, settings);

  ASSERT_EQ(outcome.episodes.size(), 3u);
  EXPECT_TRUE(outcome.complete());
  for (const auto& e : outcome.episodes) {
    ASSERT_TRUE(e.done) << "episode " << e.index;
    if (e.seed == 101) {
      EXPECT_FALSE(e.success);
      EXPECT_EQ(e.attempts, 3u);
      EXPECT_NE(e.error.find("gave up after 3 attempts"), std::string::npos) << e.error;
      EXPECT_NE(e.error.find("lost"), std::string::npos) << e.error;
    } else {
      EXPECT_TRUE(e.success) << "episode " << e.index << ": " << e.error;
      EXPECT_EQ(e.steps, 7u);
      EXPECT_TRUE(e.error.empty()) << e.error;
    }
  }
  EXPECT_EQ(workers.crashes(), 3) << "the crashing episode was not tried exactly 3 times";
}

}  // namespace
}  // namespace fdp::testing
