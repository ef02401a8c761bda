// fdp_sim evaluating through the distributed graph: `fdp_sim eval --policy router` against a
// real fdp_router with four fdp_actor processes gives the same episodes (success, length,
// total reward) as the same checkpoint evaluated in process, for the same seeds. Domain 112.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <filesystem>
#include <map>
#include <mutex>

#include "learner/sim_policy.h"
#include "policy/policy.h"
#include "sim_worker/evaluate.h"
#include "sim_worker/suite.h"
#include "tests/graph/graph_harness.h"

namespace fdp::testing {
namespace {

using namespace std::chrono_literals;

TEST(graph_sim, router_backed_eval_matches_in_process_eval) {
  const auto ckpt = (std::filesystem::temp_directory_path() /
                     ("fdp_sim_eval_test_" + std::to_string(getpid()) + ".pb"))
                        .string();
  write_test_checkpoint(ckpt, 4, 3);
  const std::string task = "reach";
  const int episodes = 3;
  const uint64_t seed = 11;

  // In process.
  auto shared = std::make_shared<policy::Policy>(policy::Policy::load(ckpt));
  sim::EvalOptions eo;
  eo.episodes = episodes;
  eo.seed = seed;
  eo.threads = 1;
  auto report = sim::evaluate(
      {sim::load_task(task)},
      [&] {
        return std::make_unique<learner::InProcessPolicy>(shared, ckpt, policy::ActOptions{});
      },
      eo);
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
  std::this_thread::sleep_for(300ms);

  std::lock_guard<std::mutex> lock(mutex);
  ASSERT_EQ(remote.size(), size_t(episodes));
  for (const auto& local : report.tasks[0].episodes) {
    ASSERT_TRUE(remote.count(local.seed)) << "no remote episode with seed " << local.seed;
    const auto& r = remote.at(local.seed);
    EXPECT_EQ(r.task_name, task);
    EXPECT_EQ(r.policy, "router");
    EXPECT_EQ(r.success, local.success) << "seed " << local.seed;
    EXPECT_EQ(int(r.steps), local.length) << "seed " << local.seed;
    EXPECT_NEAR(r.total_reward, local.total_reward, 1e-3 * (1 + std::abs(local.total_reward)))
        << "seed " << local.seed;
  }
  std::filesystem::remove(ckpt);
}

}  // namespace
}  // namespace fdp::testing
