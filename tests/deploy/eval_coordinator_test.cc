// fdp_ctl eval's coordinator (deploy/ctl/eval_coordinator.h) over real DDS against scripted
// simulation workers in this process: heartbeats on fdp_statistics, episodes on
// fdp_episode_request / fdp_episode_result, as `fdp_sim worker` speaks them. One seed crashes
// whichever worker runs it (the worker stops, a restarted one with a new id appears, as under
// fdp_launch): the coordinator gives that episode up after max_attempts with the reason, counts
// the others once, and returns. Domain 210. A worker that forges results and sends films
// nobody asked for, too large or not mp4s, is refused by name while its true results count
// (Fast DDS, a 400 KB film). Domain 211.
#include <gtest/gtest.h>
#include <unistd.h>

#include <atomic>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iterator>
#include <mutex>
#include <random>
#include <thread>

#include "deploy/ctl/eval_coordinator.h"
#include "deploy/ctl/graph_monitor.h"
#include "transport/participant.h"

namespace fdp::testing {
namespace {

namespace tp = fdp::transport;
using namespace std::chrono_literals;

// An episode worker's heartbeat as `fdp_sim worker` sends it (idle, nothing queued), every
// 100 ms under the id `id()` returns, until `stop`.
std::thread idle_heartbeat(tp::Writer<tp::Statistics>& stats, const std::atomic<bool>& stop,
                           std::function<std::string()> id) {
  return std::thread([&stats, &stop, id = std::move(id)] {
    while (!stop) {
      tp::Statistics s;
      s.source_id = id();
      s.names = {"episodes_done", "busy", "queued"};
      s.values = {0, 0, 0};
      stats.write(s);
      std::this_thread::sleep_for(100ms);
    }
  });
}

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
    heartbeat_ = idle_heartbeat(stats_, stop_, [this] {
      std::lock_guard<std::mutex> lock(mutex_);
      return id_;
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

// One worker whose answers `answer` writes (several per request, or none).
class AnsweringWorker {
 public:
  using Answer = std::function<std::vector<tp::EpisodeResult>(const tp::EpisodeRequest&)>;
  AnsweringWorker(std::shared_ptr<tp::Participant> p, std::string id, Answer answer)
      : participant_(std::move(p)), id_(std::move(id)), answer_(std::move(answer)) {
    stats_ = participant_->create_writer<tp::Statistics>();
    results_ = participant_->create_writer<tp::EpisodeResult>();
    tp::ReaderCallbacks<tp::EpisodeRequest> cb;
    cb.on_data = [this](const tp::EpisodeRequest& r, const tp::SampleInfo& info) {
      if (!info.valid_data || r.worker_id != id_) return;
      {
        std::lock_guard<std::mutex> lock(mutex_);
        requests_seen_.push_back(r);
      }
      for (const auto& res : answer_(r)) results_.write(res);
    };
    requests_ = participant_->create_reader<tp::EpisodeRequest>(cb);
    heartbeat_ = idle_heartbeat(stats_, stop_, [this] { return id_; });
  }
  ~AnsweringWorker() {
    stop_ = true;
    heartbeat_.join();
  }
  std::vector<tp::EpisodeRequest> requests_seen() {
    std::lock_guard<std::mutex> lock(mutex_);
    return requests_seen_;
  }

 private:
  std::shared_ptr<tp::Participant> participant_;
  std::string id_;
  Answer answer_;
  std::mutex mutex_;
  std::vector<tp::EpisodeRequest> requests_seen_;
  tp::Writer<tp::Statistics> stats_;
  tp::Writer<tp::EpisodeResult> results_;
  tp::Reader<tp::EpisodeRequest> requests_;
  std::atomic<bool> stop_{false};
  std::thread heartbeat_;
};

std::vector<uint8_t> fake_mp4(size_t bytes, uint32_t seed) {
  std::vector<uint8_t> v(bytes);
  std::mt19937 gen(seed);
  for (auto& b : v) b = uint8_t(gen());
  const char head[8] = {0, 0, 0, 0x18, 'f', 't', 'y', 'p'};
  std::copy(head, head + 8, v.begin());
  return v;
}

TEST(ctl_eval, ForgedResultsAndBadFilmsAreRefusedWhileTrueResultsCount) {
  const int domain = 211;
  const auto dir =
      std::filesystem::temp_directory_path() / fmt::format("fdp_ce_films_{}", getpid());
  std::filesystem::remove_all(dir);
  tp::ParticipantOptions o;
  o.topic_prefix = fmt::format("cf{}_", getpid());
  o.name = "hostile-worker";
  const auto film = fake_mp4(400 * 1024, 7);
  AnsweringWorker worker(tp::make_participant(tp::Vendor::kFastDds, domain, o), "sim-hostile-1",
                         [&](const tp::EpisodeRequest& r) {
                           tp::EpisodeResult ok;
                           ok.worker_id = "sim-hostile-1";
                           ok.eval_id = r.eval_id;
                           ok.episode_index = r.episode_index;
                           ok.attempt = r.attempt;
                           ok.task_name = r.task_name;
                           ok.seed = r.seed;
                           ok.steps = 9;
                           std::vector<tp::EpisodeResult> out;
                           // Forgeries first (each would claim a success), then the true answer.
                           auto forged = ok;
                           forged.success = true;
                           forged.seed = r.seed + 1000;
                           out.push_back(forged);
                           forged = ok;
                           forged.success = true;
                           forged.task_name = "door-open";
                           out.push_back(forged);
                           forged = ok;
                           forged.success = true;
                           forged.attempt = r.attempt + 5;
                           out.push_back(forged);
                           forged = ok;  // true in all but an id too long to keep or report
                           forged.success = true;
                           forged.worker_id.assign(tp::kMaxIdBytes + 1, 'w');
                           out.push_back(forged);
                           if (r.video_width == 0) {
                             forged = ok;
                             forged.success = true;
                             forged.video = film;  // unsolicited
                             out.push_back(forged);
                           } else if (r.seed == 500) {
                             ok.video = film;
                           } else {
                             ok.video.assign(2000, 'x');  // not an mp4
                           }
                           out.push_back(ok);
                           return out;
                         });
  o.name = "ctl";
  ctl::GraphMonitor monitor(tp::make_participant(tp::Vendor::kFastDds, domain, o));
  ctl::EvalPlan plan;
  plan.tasks = {"reach"};
  plan.episodes = 3;
  plan.seed = 500;
  plan.video_dir = (dir / "films").string();
  plan.videos = 2;  // seeds 500 (a true film) and 501 (not an mp4)
  plan.video_width = 64;
  plan.video_height = 48;
  ctl::EvalSettings settings;
  const auto outcome = ctl::run_evaluation(monitor, plan, settings);

  ASSERT_TRUE(outcome.complete());
  for (const auto& e : outcome.episodes) {
    EXPECT_TRUE(e.error.empty()) << e.error;
    EXPECT_FALSE(e.success) << "a forged success was counted for seed " << e.seed;
    EXPECT_EQ(e.steps, 9u);
  }
  EXPECT_EQ(outcome.refused, 3u * 4u + 1u) << "4 forgeries per episode and 1 unsolicited film";
  // The films asked for, at the size asked for; the third episode was not filmed.
  for (const auto& r : worker.requests_seen()) {
    const bool filmed = r.seed < 502;
    EXPECT_EQ(r.video_width, filmed ? 64u : 0u) << "seed " << r.seed;
    EXPECT_EQ(r.video_height, filmed ? 48u : 0u) << "seed " << r.seed;
  }
  const auto path = (dir / "films" / "reach_seed500.mp4").string();
  EXPECT_EQ(outcome.episodes[0].video, path);
  std::ifstream in(path, std::ios::binary);
  const std::vector<uint8_t> written((std::istreambuf_iterator<char>(in)), {});
  EXPECT_EQ(written, film) << "the 400 KB film did not arrive whole";
  EXPECT_TRUE(outcome.episodes[1].video.empty()) << "a film that is not an mp4 was kept";
  EXPECT_FALSE(std::filesystem::exists(dir / "films" / "reach_seed501.mp4"));
  EXPECT_TRUE(outcome.episodes[2].video.empty());
  const auto report = ctl::to_report(outcome, plan);
  EXPECT_EQ(report.tasks.at(0).detail.at(0).video, path);
  EXPECT_EQ(report.distributed->refused, outcome.refused);
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace fdp::testing
