// Scripted demonstrators: every strategy of every task succeeds on a sample of seeds (the bench
// checks all 50; docs/sim_strategies.md), and "mixed" demonstrations are multimodal.
#include <gtest/gtest.h>

#include <cmath>
#include <map>
#include <random>
#include <set>

#include "common/error.h"
#include "sim_worker/collect.h"
#include "sim_worker/scripted.h"
#include "sim_worker/suite.h"

namespace fdp::sim {
namespace {

constexpr int kSampleSeeds = 4;  // seeds 1000 + 13 k: disjoint from the bench's 0..49

class StrategyTest : public ::testing::TestWithParam<std::string> {};

TEST_P(StrategyTest, EachStrategySucceedsOnSampledSeeds) {
  auto task = load_task(GetParam());
  for (const auto& name : task->strategy_names()) {
    std::vector<uint64_t> seeds;
    for (int k = 0; k < kSampleSeeds; ++k) seeds.push_back(1000 + 13 * k);
    BatchOptions bo;
    bo.threads = 1;
    auto results = run_episodes(
        task, [name] { return std::make_unique<ScriptedPolicy>(name); }, seeds, bo);
    int ok = 0;
    for (const auto& r : results) {
      ok += r.success;
      EXPECT_EQ(r.tag, name);
      if (r.success) {
        EXPECT_LE(r.first_success_step, task->max_steps());
      }
    }
    // >= 90% of the sample (all of 4).
    EXPECT_GE(ok, static_cast<int>(std::ceil(0.9 * kSampleSeeds)))
        << task->name() << " strategy " << name;
  }
  EXPECT_EQ(mujoco_warning_count(), 0);
}

// Holding still never solves a task (the predicate is not met at reset or by itself), and random
// actions keep the simulation finite and warning-free.
TEST_P(StrategyTest, HoldingStillFailsAndRandomActionsStayFinite) {
  auto task = load_task(GetParam());
  Env env(task);
  for (uint64_t seed = 0; seed < 3; ++seed) {
    Observation o = env.reset(seed);
    const Action hold = {o.low_dim[0], o.low_dim[1], o.low_dim[2], -1};
    while (!env.done()) env.step(hold);
    EXPECT_FALSE(env.succeeded()) << task->name() << " seed " << seed;
  }
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(0, 1);
  env.reset(99);
  for (int i = 0; i < 150; ++i) {
    Action a;
    for (int k = 0; k < kActionDim; ++k)
      a[k] = kActionLayout[k].lo + (kActionLayout[k].hi - kActionLayout[k].lo) * u(rng);
    const auto r = env.step(a);
    for (double v : r.obs.low_dim) ASSERT_TRUE(std::isfinite(v)) << task->name() << " step " << i;
  }
  EXPECT_EQ(mujoco_warning_count(), 0) << task->name();
}

INSTANTIATE_TEST_SUITE_P(sim_all_tasks, StrategyTest,
                         ::testing::Values("reach", "push", "pick-place", "drawer-open",
                                           "drawer-close", "door-open", "door-close", "window-open",
                                           "window-close", "button-press", "button-press-topdown",
                                           "peg-insert-side", "reach-wall", "pick-place-wall"),
                         [](const auto& info) {
                           std::string s = info.param;
                           for (auto& c : s)
                             if (c == '-') c = '_';
                           return s;
                         });

TEST(sim_strategies, MixedPicksSeveralStrategiesWithDistinctPaths) {
  auto task = load_task("reach-wall");
  std::map<std::string, std::vector<double>> mean_x;  // strategy -> hand x at mid-episode
  for (uint64_t seed = 0; seed < 12; ++seed) {
    Env env(task);
    ScriptedPolicy p("mixed");
    EpisodeOptions eo;
    eo.seed = seed;
    EpisodeRecord rec;
    auto r = run_episode(env, p, eo, &rec);
    ASSERT_TRUE(r.success);
    EXPECT_EQ(r.tag, task->spec().strategy(ScriptedPolicy::mixed_choice(*task, seed)).name());
    // Hand x relative to the wall when passing it.
    double best = 0;
    for (const auto& o : rec.obs)
      if (std::abs(o[1] - o[5]) < 0.02) best = o[0] - o[4];
    mean_x[r.tag].push_back(best);
  }
  ASSERT_EQ(mean_x.size(), 2u) << "12 seeds should draw both routes";
  for (double x : mean_x["left"]) EXPECT_LT(x, -0.12);
  for (double x : mean_x["right"]) EXPECT_GT(x, 0.12);
}

TEST(sim_strategies, UnknownStrategyIsAnInputError) {
  auto task = load_task("push");
  ScriptedPolicy p("sideways");
  EXPECT_THROW(p.reset(*task, 0), InputError);
}

}  // namespace
}  // namespace fdp::sim
