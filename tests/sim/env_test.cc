// Env: layouts, action clamping, determinism, state save/restore, success-at-any-step.
#include <gtest/gtest.h>

#include <cmath>

#include "sim_worker/env.h"
#include "sim_worker/runner.h"
#include "sim_worker/scripted.h"
#include "sim_worker/suite.h"

namespace fdp::sim {
namespace {

std::vector<std::array<double, kObsDim>> rollout(const std::shared_ptr<const Task>& task,
                                                 uint64_t seed, const std::string& strategy) {
  Env env(task);
  ScriptedPolicy p(strategy);
  EpisodeOptions eo;
  eo.seed = seed;
  EpisodeRecord rec;
  run_episode(env, p, eo, &rec);
  return rec.obs;
}

TEST(sim_env, LayoutsAreContiguousAndDocumented) {
  int off = 0;
  for (const auto& f : kObsLayout) {
    EXPECT_EQ(f.offset, off) << f.name;
    off += f.size;
  }
  EXPECT_EQ(off, kObsDim);
  for (const auto& a : kActionLayout) EXPECT_LT(a.lo, a.hi);
}

TEST(sim_env, ObservationMatchesSimulatorQuantities) {
  auto task = load_task("pick-place");
  Env env(task);
  Observation o = env.reset(5);
  const mjData* d = env.data();
  for (int k = 0; k < 3; ++k) EXPECT_EQ(o.low_dim[k], d->site_xpos[3 * task->tcp_site + k]);
  EXPECT_NEAR(o.low_dim[3], 2 * kMaxFingerOpening, 1e-12);  // starts open
  for (int k = 0; k < 3; ++k) EXPECT_EQ(o.low_dim[4 + k], d->site_xpos[3 * task->obj_site[0] + k]);
  EXPECT_NEAR(o.low_dim[7], 1.0, 1e-9);  // block starts upright
  EXPECT_EQ(o.low_dim[11], 0.0);         // obj1 slot unused
  EXPECT_EQ(o.low_dim[14], 1.0);         // unused quat is identity
  for (int k = 0; k < 3; ++k) EXPECT_EQ(o.low_dim[18 + k], d->site_xpos[3 * task->goal_site + k]);
  EXPECT_EQ(o.low_dim[21], 0.0);
  EXPECT_EQ(o.task_id, 2);
  // Close the gripper on nothing: the opening shrinks to ~0.
  Action a = {o.low_dim[0], o.low_dim[1], o.low_dim[2], 1.0};
  for (int i = 0; i < 30; ++i) o = env.step(a).obs;
  EXPECT_LT(o.low_dim[3], 0.005);
  EXPECT_NEAR(o.low_dim[21], 30.0 / task->max_steps(), 1e-12);
}

TEST(sim_env, ResetRangesAreRespectedAndSeedsDiffer) {
  auto task = load_task("push");
  Env env(task);
  std::set<double> xs;
  for (uint64_t s = 0; s < 20; ++s) {
    Observation o = env.reset(s);
    const double px = o.low_dim[4], py = o.low_dim[5];
    EXPECT_GE(px, -0.1);
    EXPECT_LE(px, 0.1);
    EXPECT_GE(py, 0.5);
    EXPECT_LE(py, 0.58);
    // Goal is placed relative to the puck.
    EXPECT_GE(o.low_dim[19] - py, 0.14 - 1e-9);
    EXPECT_LE(o.low_dim[19] - py, 0.2 + 1e-9);
    xs.insert(px);
  }
  EXPECT_EQ(xs.size(), 20u);
}

TEST(sim_env, MotionPerStepIsClampedAndActionsClipped) {
  auto task = load_task("reach");
  Env env(task);
  env.reset(1);
  const double* mp = env.data()->mocap_pos + 3 * task->mocap_id;
  double prev[3] = {mp[0], mp[1], mp[2]};
  Action far = {5.0, 5.0, 5.0, 0.0};  // far outside the workspace
  for (int i = 0; i < 100; ++i) {
    env.step(far);
    const double d =
        std::sqrt((mp[0] - prev[0]) * (mp[0] - prev[0]) + (mp[1] - prev[1]) * (mp[1] - prev[1]) +
                  (mp[2] - prev[2]) * (mp[2] - prev[2]));
    EXPECT_LE(d, kMaxMotionPerStep + 1e-12);
    std::copy(mp, mp + 3, prev);
  }
  // Ends at the clipped corner of the workspace, the hand following the mocap target.
  EXPECT_NEAR(mp[0], kActionLayout[0].hi, 1e-12);
  EXPECT_NEAR(mp[1], kActionLayout[1].hi, 1e-12);
  EXPECT_NEAR(mp[2], kActionLayout[2].hi, 1e-12);
  const Observation o = env.observe();
  EXPECT_NEAR(o.low_dim[0], kActionLayout[0].hi, 0.01);
  EXPECT_NEAR(o.low_dim[2], kActionLayout[2].hi, 0.01);
  const Action nan = {NAN, 0.5, 0.2, 7.0};
  const Action c = clip_action(nan);
  EXPECT_EQ(c[0], 0.0);
  EXPECT_EQ(c[3], 1.0);
}

TEST(sim_env, SameSeedSameEpisodeBitForBit) {
  for (const char* name : {"push", "door-close", "peg-insert-side"}) {
    auto task = load_task(name);
    const auto a = rollout(task, 11, "mixed");
    const auto b = rollout(task, 11, "mixed");
    ASSERT_EQ(a.size(), b.size()) << name;
    for (size_t t = 0; t < a.size(); ++t)
      for (int k = 0; k < kObsDim; ++k) ASSERT_EQ(a[t][k], b[t][k]) << name << " t=" << t;
    const auto c = rollout(task, 12, "mixed");
    EXPECT_NE(a.front(), c.front()) << name << ": different seeds, same initial state";
  }
}

TEST(sim_env, StateRestoreContinuesExactly) {
  auto task = load_task("drawer-open");
  Env env(task);
  ScriptedPolicy p("pinch-front");
  EpisodeOptions eo;
  eo.seed = 3;
  EpisodeRecord rec;
  run_episode(env, p, eo, &rec);
  ASSERT_GT(rec.states.size(), 60u);
  EXPECT_EQ(static_cast<int>(rec.states[0].size()), Env::state_size(task->model()));
  // Restart from the middle of the episode.
  const auto rep_mid = [&](size_t from) {
    std::vector<std::vector<double>> s(rec.states.begin() + from, rec.states.end());
    std::vector<Action> a(rec.actions.begin() + from, rec.actions.end());
    Env other(task);
    return replay_episode(other, s, a);
  };
  auto r0 = rep_mid(0);
  EXPECT_TRUE(r0.bitwise_equal) << "first mismatch at " << r0.first_mismatch_step;
  EXPECT_TRUE(r0.success);
  auto r50 = rep_mid(50);
  EXPECT_TRUE(r50.bitwise_equal) << "first mismatch at " << r50.first_mismatch_step;
  // A perturbed action breaks reproduction, and the report says where.
  std::vector<Action> bad = rec.actions;
  bad[20][0] += 1e-3;
  Env other(task);
  auto rb = replay_episode(other, rec.states, bad);
  EXPECT_FALSE(rb.bitwise_equal);
  EXPECT_EQ(rb.first_mismatch_step, 21);
  EXPECT_GT(rb.max_state_error, 0.0);
}

TEST(sim_env, SuccessCountsIfAnyStepMeetsThePredicate) {
  auto task = load_task("reach");
  Env env(task);
  Observation o = env.reset(4);
  const double gx = o.low_dim[18], gy = o.low_dim[19], gz = o.low_dim[20];
  bool reached = false;
  for (int i = 0; i < 80 && !reached; ++i) reached = env.step({gx, gy, gz, -1}).success;
  ASSERT_TRUE(reached);
  const int first = env.first_success_step();
  EXPECT_GT(first, 0);
  // Move away: the predicate no longer holds, the episode still counts as a success.
  StepResult r;
  for (int i = 0; i < 40; ++i) r = env.step({gx, gy - 0.3, gz, -1});
  EXPECT_FALSE(r.success);
  EXPECT_EQ(r.reward, 0.0);
  EXPECT_FALSE(env.success_now());
  EXPECT_TRUE(env.succeeded());
  EXPECT_EQ(env.first_success_step(), first);
  EXPECT_EQ(mujoco_warning_count(), 0);
}

}  // namespace
}  // namespace fdp::sim
