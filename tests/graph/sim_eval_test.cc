// fdp_sim evaluating through the distributed graph: `fdp_sim eval --policy router` against a
// real fdp_router with four fdp_actor processes gives the same episodes (success, length,
// total reward) as the same checkpoint evaluated in process, for the same seeds. Domain 112.
// `fdp_ctl eval` over two `fdp_sim worker`s, one of them killed mid-evaluation, counts every
// episode once with the same results. Domain 118. A router killed -9 mid-evaluation: domain 209.
// An image policy evaluated by `fdp_ctl eval` over workers that render frames: domain 142.
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <mutex>
#include <set>
#include <thread>

#include <opencv2/videoio.hpp>

#include "learner/sim_policy.h"
#include "policy/policy.h"
#include "sim_worker/evaluate.h"
#include "sim_worker/suite.h"
#include "tests/graph/eval_check.h"
#include "tests/graph/graph_harness.h"

namespace fdp::testing {
namespace {

using namespace std::chrono_literals;

// Waits (up to 10 s) until `remote` holds `n` episodes; the worker may have exited while its
// results are still on their way to our reader.
void wait_results(std::unique_lock<std::mutex>& lock,
                  const std::map<uint64_t, tp::EpisodeResult>& remote, int n) {
  const auto deadline = std::chrono::steady_clock::now() + 10s;
  while (remote.size() < size_t(n) && std::chrono::steady_clock::now() < deadline) {
    lock.unlock();
    std::this_thread::sleep_for(20ms);
    lock.lock();
  }
}

// `n` `fdp_sim worker`s with `args` on the `dds` place, each awaited until it prints its ready
// line; false (and a test failure naming it) when one does not start.
bool start_workers(int n, const std::vector<std::string>& dds, const std::vector<std::string>& args,
                   std::vector<std::unique_ptr<ChildProcess>>& workers) {
  for (int i = 0; i < n; ++i) {
    std::vector<std::string> argv = {FDP_SIM_BIN, "worker"};
    argv.insert(argv.end(), args.begin(), args.end());
    argv.insert(argv.end(), dds.begin(), dds.end());
    workers.push_back(std::make_unique<ChildProcess>(argv));
    if (!workers.back()->read_line(30s)) {
      ADD_FAILURE() << "worker " << i << " did not start";
      return false;
    }
  }
  return true;
}

// Router-backed episodes (by seed) against the in-process report of the same checkpoint.
void expect_episodes_match(const sim::EvalReport& report,
                           const std::map<uint64_t, tp::EpisodeResult>& remote,
                           const std::string& task) {
  for (const auto& local : report.tasks[0].episodes) {
    ASSERT_TRUE(remote.count(local.seed)) << "no remote episode with seed " << local.seed;
    const auto& r = remote.at(local.seed);
    EXPECT_EQ(r.task_name, task);
    EXPECT_EQ(r.policy, "router");
    EXPECT_EQ(r.success, local.success) << "seed " << local.seed;
    EXPECT_EQ(int(r.steps), local.success ? local.first_success_step : local.length)
        << "seed " << local.seed;
    EXPECT_NEAR(r.total_reward, local.total_reward, 1e-3 * (1 + std::abs(local.total_reward)))
        << "seed " << local.seed;
  }
}

TEST(graph_sim, router_backed_eval_matches_in_process_eval) {
  const auto ckpt = (std::filesystem::temp_directory_path() /
                     ("fdp_sim_eval_test_" + std::to_string(getpid()) + ".pb"))
                        .string();
  write_test_checkpoint(ckpt, 4, 3);
  const std::string task = "reach";
  const int episodes = 3;
  const uint64_t seed = 11;

  const auto report = in_process_eval(ckpt, task, episodes, seed);
  ASSERT_EQ(report.tasks.size(), 1u);
  ASSERT_EQ(report.tasks[0].episodes.size(), size_t(episodes));

  // Through the graph, collecting the worker's EpisodeResults.
  GraphPlace place{112, fmt::format("s{}_", getpid()), tp::Vendor::kCycloneDds,
                   tp::Vendor::kFastDds};
  Graph g({FDP_ROUTER_BIN, FDP_ACTOR_BIN}, place, ckpt);
  g.start(4, {"--step-deadline-ms", "5000"});
  GraphClient watcher(tp::Vendor::kCycloneDds, place.domain, place.prefix, "watcher");
  std::mutex mutex;
  std::map<uint64_t, tp::EpisodeResult> remote;
  tp::ReaderCallbacks<tp::EpisodeResult> cb;
  cb.on_data = [&](const tp::EpisodeResult& r, const tp::SampleInfo& info) {
    if (!info.valid_data) return;
    std::lock_guard<std::mutex> lock(mutex);
    remote[r.seed] = r;
  };
  auto results = watcher.participant().create_reader<tp::EpisodeResult>(cb);
  ASSERT_TRUE(watcher.wait_live(4, 60s));

  ChildProcess sim({FDP_SIM_BIN, "eval", "--task", task, "--episodes", std::to_string(episodes),
                    "--seed", std::to_string(seed), "--threads", "1", "--policy", "router", "--dds",
                    "fastdds", "--domain", std::to_string(place.domain), "--topic-prefix",
                    place.prefix});
  auto status = sim.wait(120s);
  ASSERT_TRUE(status) << "fdp_sim eval did not finish";
  ASSERT_TRUE(WIFEXITED(*status) && WEXITSTATUS(*status) == 0) << "fdp_sim status " << *status;
  std::unique_lock<std::mutex> lock(mutex);
  wait_results(lock, remote, episodes);
  ASSERT_EQ(remote.size(), size_t(episodes)) << "awaited every episode's result for 10 s";
  expect_episodes_match(report, remote, task);
  std::filesystem::remove(ckpt);
}

// fdp_sim eval --policy router while the router is killed -9 and started again (what fdp_launch's
// restart policy does): requests lost with the router and those answered unavailable while it
// re-discovers the actors are asked again with the same observation and seed, so every episode
// runs once and equals the in-process one. Domain 209.
TEST(graph_sim, router_backed_eval_continues_across_a_router_kill) {
  const auto ckpt = (std::filesystem::temp_directory_path() /
                     ("fdp_sim_eval_kill_" + std::to_string(getpid()) + ".pb"))
                        .string();
  write_test_checkpoint(ckpt, 4, 3);
  const std::string task = "reach";
  const int episodes = 3;
  const uint64_t seed = 31;
  const auto report = in_process_eval(ckpt, task, episodes, seed);

  GraphPlace place{209, fmt::format("k{}_", getpid()), tp::Vendor::kCycloneDds,
                   tp::Vendor::kCycloneDds};
  Graph g({FDP_ROUTER_BIN, FDP_ACTOR_BIN}, place, ckpt);
  g.start(4, {"--step-deadline-ms", "5000"});
  GraphClient watcher(tp::Vendor::kCycloneDds, place.domain, place.prefix, "watcher");
  std::mutex mutex;
  std::map<uint64_t, tp::EpisodeResult> remote;
  size_t heard = 0;
  tp::ReaderCallbacks<tp::EpisodeResult> cb;
  cb.on_data = [&](const tp::EpisodeResult& r, const tp::SampleInfo& info) {
    if (!info.valid_data) return;
    std::lock_guard<std::mutex> lock(mutex);
    remote[r.seed] = r;
    ++heard;
  };
  auto results = watcher.participant().create_reader<tp::EpisodeResult>(cb);
  ASSERT_TRUE(watcher.wait_live(4, 60s));

  // The worker speaks Fast DDS, as in router_backed_eval_matches_in_process_eval: once (1 run in
  // 8), a Cyclone DDS fdp_sim hung at exit after its router had been killed -9 (not diagnosed).
  ChildProcess sim({FDP_SIM_BIN, "eval", "--task", task, "--episodes", std::to_string(episodes),
                    "--seed", std::to_string(seed), "--threads", "1", "--policy", "router", "--dds",
                    "fastdds", "--domain", std::to_string(place.domain), "--topic-prefix",
                    place.prefix});
  // Mid-evaluation: once the router has answered some of the worker's requests.
  ASSERT_TRUE(watcher.wait_stats(
      "router", [](const auto& s) { return s.count("replies_ok") && s.at("replies_ok") >= 20; },
      120s))
      << "the router never answered 20 requests";
  g.router()->kill(SIGKILL);
  g.router()->wait(10s);
  g.start_router({"--step-deadline-ms", "5000"});
  auto status = sim.wait(240s);
  ASSERT_TRUE(status) << "fdp_sim eval did not finish";
  ASSERT_TRUE(WIFEXITED(*status) && WEXITSTATUS(*status) == 0) << "fdp_sim status " << *status;
  std::unique_lock<std::mutex> lock(mutex);
  wait_results(lock, remote, episodes);
  ASSERT_EQ(remote.size(), size_t(episodes)) << "awaited every episode's result for 10 s";
  EXPECT_EQ(heard, size_t(episodes)) << "an episode was reported twice";
  expect_episodes_match(report, remote, task);
  // The restarted router served the rest of the evaluation.
  auto s = watcher.wait_stats(
      "router", [](const auto& s) { return s.count("replies_ok") && s.at("replies_ok") > 0; }, 10s);
  ASSERT_TRUE(s);
  std::filesystem::remove(ckpt);
}

TEST(graph_sim, ctl_eval_spreads_episodes_and_survives_a_lost_worker) {
  const auto dir =
      std::filesystem::temp_directory_path() / fmt::format("fdp_ctl_eval_{}", getpid());
  std::filesystem::create_directories(dir);
  const auto ckpt = (dir / "k4.pb").string();
  write_test_checkpoint(ckpt, 4, 3);
  const int episodes = 6;
  const uint64_t seed = 21;
  const auto report = in_process_eval(ckpt, "reach", episodes, seed);

  GraphPlace place{118, fmt::format("c{}_", getpid()), tp::Vendor::kCycloneDds,
                   tp::Vendor::kCycloneDds};
  Graph g({FDP_ROUTER_BIN, FDP_ACTOR_BIN}, place, ckpt);
  g.start(4, {"--step-deadline-ms", "5000"});
  GraphClient watcher(tp::Vendor::kCycloneDds, place.domain, place.prefix, "watcher");
  std::mutex mutex;
  std::vector<tp::EpisodeResult> heard;
  tp::ReaderCallbacks<tp::EpisodeResult> cb;
  cb.on_data = [&](const tp::EpisodeResult& r, const tp::SampleInfo& info) {
    if (!info.valid_data) return;
    std::lock_guard<std::mutex> lock(mutex);
    heard.push_back(r);
  };
  auto results = watcher.participant().create_reader<tp::EpisodeResult>(cb);
  // The episode requests fdp_ctl sends, to kill a worker while it has one in hand.
  std::vector<tp::EpisodeRequest> sent;
  tp::ReaderCallbacks<tp::EpisodeRequest> rcb;
  rcb.on_data = [&](const tp::EpisodeRequest& r, const tp::SampleInfo& info) {
    if (!info.valid_data) return;
    std::lock_guard<std::mutex> lock(mutex);
    sent.push_back(r);
  };
  auto requests = watcher.participant().create_reader<tp::EpisodeRequest>(rcb);
  ASSERT_TRUE(watcher.wait_live(4, 60s));
  const std::vector<std::string> dds = {"--dds",          "cyclonedds",
                                        "--domain",       std::to_string(place.domain),
                                        "--topic-prefix", place.prefix};
  std::vector<std::unique_ptr<ChildProcess>> workers;
  ASSERT_TRUE(start_workers(2, dds, {}, workers));
  const auto json = (dir / "eval.json").string();
  std::vector<std::string> argv = {FDP_CTL_BIN,
                                   "eval",
                                   "--tasks",
                                   "reach",
                                   "--episodes",
                                   std::to_string(episodes),
                                   "--seed",
                                   std::to_string(seed),
                                   "--json",
                                   json,
                                   "--worker-timeout-ms",
                                   "2500"};
  argv.insert(argv.end(), dds.begin(), dds.end());
  ChildProcess ctl(argv);

  // Once a worker has answered, kill it -9 while it runs its next episode: when fdp_ctl has sent
  // it an episode request it has not answered yet.
  auto poll = [&](const std::function<bool()>& done, std::chrono::seconds timeout) {
    const auto until = std::chrono::steady_clock::now() + timeout;
    while (std::chrono::steady_clock::now() < until) {
      {
        std::lock_guard<std::mutex> lock(mutex);
        if (done()) return true;
      }
      std::this_thread::sleep_for(5ms);
    }
    return false;
  };
  pid_t victim = -1;
  std::string victim_id;
  ASSERT_TRUE(poll(
      [&] {
        if (heard.empty()) return false;
        victim_id = heard.front().worker_id;
        const pid_t pid = std::stoi(victim_id.substr(victim_id.rfind('-') + 1));
        for (auto& w : workers) {
          if (w->pid() == pid) victim = pid;
        }
        return true;
      },
      60s))
      << "awaited a first episode result from a worker for 60 s";
  ASSERT_GT(victim, 0) << "the first result's worker " << victim_id << " is none of ours";
  ASSERT_TRUE(poll(
      [&] {
        for (const auto& r : sent) {
          if (r.worker_id != victim_id) continue;
          const bool answered = std::any_of(heard.begin(), heard.end(), [&](const auto& h) {
            return h.worker_id == victim_id && h.episode_index == r.episode_index &&
                   h.attempt == r.attempt;
          });
          if (!answered) return true;
        }
        return false;
      },
      120s))
      << "awaited an episode request to " << victim_id << " it had not answered, for 120 s";
  for (auto& w : workers) {
    if (w->pid() == victim) w->kill(SIGKILL);
  }
  auto status = ctl.wait(240s);
  ASSERT_TRUE(status) << "fdp_ctl eval did not finish";
  ASSERT_TRUE(WIFEXITED(*status) && WEXITSTATUS(*status) == 0) << "fdp_ctl status " << *status;

  std::ifstream in(json);
  const std::string text((std::istreambuf_iterator<char>(in)), {});
  const auto check = expect_ctl_report_matches(text, report);
  EXPECT_GE(check.rerun, 1u) << "the killed worker's episode was not re-run: " << text;
  const auto file = report::read(json);
  ASSERT_TRUE(file.distributed.has_value());
  EXPECT_GE(file.distributed->reassigned, 1u);
  std::filesystem::remove_all(dir);
}

// An image policy through the whole graph: `fdp_sim worker --images 16x16` renders every
// observation and sends the frames, the router encodes them, and `fdp_ctl eval` over two workers
// reports the episodes the checkpoint gives in process (rendered the same way).
TEST(graph_sim, ctl_eval_of_an_image_policy_over_rendering_workers_matches_in_process) {
  const auto dir =
      std::filesystem::temp_directory_path() / fmt::format("fdp_ctl_eval_images_{}", getpid());
  std::filesystem::create_directories(dir);
  const auto ckpt = (dir / "images.pb").string();
  write_test_checkpoint(ckpt, 2, 3, 32, 16);
  const int episodes = 4;
  const uint64_t seed = 31;
  const auto report = in_process_eval(ckpt, "reach", episodes, seed);

  GraphPlace place{142, fmt::format("i{}_", getpid()), tp::Vendor::kCycloneDds,
                   tp::Vendor::kCycloneDds};
  Graph g({FDP_ROUTER_BIN, FDP_ACTOR_BIN}, place, ckpt);
  g.start(2, {"--step-deadline-ms", "5000"});
  GraphClient watcher(tp::Vendor::kCycloneDds, place.domain, place.prefix, "watcher");
  ASSERT_TRUE(watcher.wait_live(2, 60s));
  const std::vector<std::string> dds = {"--dds",          "cyclonedds",
                                        "--domain",       std::to_string(place.domain),
                                        "--topic-prefix", place.prefix};
  std::vector<std::unique_ptr<ChildProcess>> workers;
  ASSERT_TRUE(start_workers(2, dds, {"--images", "16x16"}, workers));
  const auto json = (dir / "eval.json").string();
  const auto films = dir / "films";
  std::vector<std::string> argv = {FDP_CTL_BIN,    "eval",
                                   "--tasks",      "reach",
                                   "--episodes",   std::to_string(episodes),
                                   "--seed",       std::to_string(seed),
                                   "--json",       json,
                                   "--video-dir",  films.string(),
                                   "--videos",     "2",
                                   "--video-size", "48x32"};
  argv.insert(argv.end(), dds.begin(), dds.end());
  ChildProcess ctl(argv);
  auto status = ctl.wait(240s);
  ASSERT_TRUE(status) << "fdp_ctl eval did not finish";
  ASSERT_TRUE(WIFEXITED(*status) && WEXITSTATUS(*status) == 0) << "fdp_ctl status " << *status;
  std::ifstream in(json);
  const std::string text((std::istreambuf_iterator<char>(in)), {});
  const auto check = expect_ctl_report_matches(text, report);
  // (Without the frames every request is refused, so no episode could have run.)
  EXPECT_EQ(check.episodes, size_t(episodes));
  // --video-dir: the workers filmed the first two episodes (one frame per state) and the report
  // names the films; the others were not filmed.
  const auto ctl_report = report::read(json);
  const auto& detail = ctl_report.tasks.at(0).detail;
  ASSERT_EQ(detail.size(), size_t(episodes));
  for (size_t k = 0; k < detail.size(); ++k) {
    const auto path = films / fmt::format("reach_seed{}.mp4", seed + k);
    if (k >= 2) {
      EXPECT_TRUE(detail[k].video.empty()) << detail[k].video;
      EXPECT_FALSE(std::filesystem::exists(path)) << path;
      continue;
    }
    EXPECT_EQ(detail[k].video, path.string());
    cv::VideoCapture worker_film(path.string());
    ASSERT_TRUE(worker_film.isOpened()) << path;
    int n = 0;
    for (cv::Mat f; worker_film.read(f); ++n) EXPECT_EQ(f.cols, 48);
    if (!detail[k].success) {
      EXPECT_EQ(n, sim::load_task("reach")->max_steps() + 1) << path;
    }
  }
  // A film too large to hold is refused by name before anything is rendered, and the worker
  // goes on serving: the next request (no film) runs.
  {
    std::mutex mutex;
    std::vector<tp::EpisodeResult> answers;
    tp::ReaderCallbacks<tp::EpisodeResult> cb;
    cb.on_data = [&](const tp::EpisodeResult& r, const tp::SampleInfo& info) {
      if (!info.valid_data || r.eval_id != "hostile") return;
      std::lock_guard<std::mutex> lock(mutex);
      answers.push_back(r);
    };
    auto results = watcher.participant().create_reader<tp::EpisodeResult>(cb);
    auto requests = watcher.participant().create_writer<tp::EpisodeRequest>();
    ASSERT_TRUE(requests.wait_for_matched(2, 10s));
    ASSERT_TRUE(results.wait_for_matched(2, 10s));
    tp::EpisodeRequest big;
    big.eval_id = "hostile";
    big.worker_id = detail[0].worker;
    big.task_name = "reach";
    big.seed = 5;
    big.video_width = big.video_height = 1920;
    requests.write(big);
    auto plain = big;
    plain.episode_index = 1;
    plain.video_width = plain.video_height = 0;
    requests.write(plain);
    // Every answer so far once `n` have come (or the timeout passed).
    auto await = [&](size_t n, std::chrono::seconds timeout) {
      const auto until = std::chrono::steady_clock::now() + timeout;
      while (std::chrono::steady_clock::now() < until) {
        {
          std::lock_guard<std::mutex> lock(mutex);
          if (answers.size() >= n) break;
        }
        std::this_thread::sleep_for(20ms);
      }
      std::lock_guard<std::mutex> lock(mutex);
      return answers;
    };
    const auto first = await(2, 120s);
    ASSERT_EQ(first.size(), 2u) << "the worker stopped answering after a hostile film request";
    EXPECT_NE(first[0].error.find("MiB a worker holds"), std::string::npos) << first[0].error;
    EXPECT_TRUE(first[0].video.empty());
    EXPECT_TRUE(first[1].error.empty()) << first[1].error;

    // A flood: 14 requests at once. At most 8 wait (and one runs); the rest are answered at once
    // with the reason, and every request gets exactly one answer.
    for (uint64_t i = 0; i < 14; ++i) {
      auto r = plain;
      r.episode_index = 100 + i;
      requests.write(r);
    }
    const auto all = await(2 + 14, 180s);
    ASSERT_EQ(all.size(), 16u) << "every flooded request gets one answer";
    size_t refused = 0;
    std::set<uint64_t> indices;
    for (size_t i = 2; i < all.size(); ++i) {
      indices.insert(all[i].episode_index);
      if (all[i].error.find("episodes queued; refused") != std::string::npos) ++refused;
    }
    EXPECT_EQ(indices.size(), 14u);
    EXPECT_GE(refused, 5u);
    EXPECT_LE(refused, 6u);
  }

  // fdp_sim eval --policy router --images renders and sends them too (it fails without).
  const auto sim_json = (dir / "sim_eval.json").string();
  std::vector<std::string> sim_argv = {FDP_SIM_BIN,    "eval",
                                       "--task",       "reach",
                                       "--episodes",   std::to_string(episodes),
                                       "--seed",       std::to_string(seed),
                                       "--threads",    "1",
                                       "--policy",     "router",
                                       "--images",     "16x16",
                                       "--json",       sim_json,
                                       "--video",      (dir / "router.mp4").string(),
                                       "--video-size", "48x32"};
  sim_argv.insert(sim_argv.end(), dds.begin(), dds.end());
  ChildProcess sim(sim_argv);
  auto sim_status = sim.wait(240s);
  ASSERT_TRUE(sim_status) << "fdp_sim eval did not finish";
  ASSERT_TRUE(WIFEXITED(*sim_status) && WEXITSTATUS(*sim_status) == 0)
      << "fdp_sim eval status " << *sim_status;
  // --video films the first episode through the router too: one frame per state.
  cv::VideoCapture film((dir / "router.mp4").string());
  ASSERT_TRUE(film.isOpened());
  int frames = 0;
  for (cv::Mat f; film.read(f); ++frames) EXPECT_EQ(f.cols, 48);
  EXPECT_EQ(frames, sim::load_task("reach")->max_steps() + 1);
  // The router-backed report has the in-process report's shape and episodes.
  const auto remote = report::read(sim_json), local = sim::to_report(report);
  EXPECT_EQ(remote.policy, "router");
  ASSERT_EQ(remote.tasks.size(), 1u);
  EXPECT_EQ(remote.tasks[0].successes, local.tasks[0].successes);
  ASSERT_EQ(remote.tasks[0].detail.size(), local.tasks[0].detail.size());
  for (size_t k = 0; k < local.tasks[0].detail.size(); ++k) {
    EXPECT_EQ(remote.tasks[0].detail[k].seed, local.tasks[0].detail[k].seed);
    EXPECT_EQ(remote.tasks[0].detail[k].success, local.tasks[0].detail[k].success);
    EXPECT_EQ(remote.tasks[0].detail[k].steps, local.tasks[0].detail[k].steps);
  }
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace fdp::testing
