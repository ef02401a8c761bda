// Episode runner and the Policy contract; parallel runs; collection into a dataset.
#include <gtest/gtest.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <set>
#include <thread>

#include "common/error.h"
#include "data/dataset.h"
#include "data/sequence_sampler.h"
#include "sim_worker/collect.h"
#include "sim_worker/evaluate.h"
#include "sim_worker/scripted.h"
#include "sim_worker/suite.h"
#include "sim_worker/vec_env.h"

namespace fdp::sim {
namespace {

// Returns chunks of 8 copies of "stay where you are", recording what it was shown.
class ChunkPolicy : public Policy {
 public:
  std::string name() const override { return "chunk"; }
  int n_obs_steps() const override { return 2; }
  void reset(const Task&, uint64_t seed) override { seeds.push_back(seed); }
  std::vector<Action> act(const std::vector<const Observation*>& h) override {
    histories.push_back({h[0]->step, h[1]->step});
    first_equal.push_back(h[0]->low_dim == h[1]->low_dim);
    const auto& o = *h.back();
    return std::vector<Action>(8, Action{o.low_dim[0], o.low_dim[1], o.low_dim[2], -1});
  }
  std::vector<uint64_t> seeds;
  std::vector<std::pair<int, int>> histories;
  std::vector<bool> first_equal;
};

TEST(sim_runner, ExecutesChunksAndPadsTheFirstHistory) {
  auto task = load_task("reach");
  Env env(task);
  ChunkPolicy p;
  EpisodeOptions eo;
  eo.seed = 9;
  eo.max_steps = 40;
  EpisodeRecord rec;
  auto r = run_episode(env, p, eo, &rec);
  EXPECT_EQ(r.length, 40);
  EXPECT_EQ(rec.actions.size(), 40u);
  EXPECT_EQ(rec.dones.back(), 1);
  EXPECT_EQ(rec.dones.front(), 0);
  ASSERT_EQ(p.histories.size(), 5u);                // 40 steps / 8 actions per chunk
  EXPECT_EQ(p.histories[0], std::make_pair(0, 0));  // first observation repeated
  EXPECT_TRUE(p.first_equal[0]);
  EXPECT_EQ(p.histories[1], std::make_pair(7, 8));
  EXPECT_EQ(p.histories[4], std::make_pair(31, 32));
  EXPECT_EQ(p.seeds, std::vector<uint64_t>{9});
}

// Chunks of 8 whose action for step t carries t (scaled, in the gripper column), predicted
// from the observation it is given: acting ahead, it begins a chunk at the step of its last
// observation and finish_act drops the actions for steps already taken.
class AheadPolicy : public Policy {
 public:
  explicit AheadPolicy(int ahead) : ahead_(ahead) {}
  std::string name() const override { return "ahead"; }
  int n_obs_steps() const override { return 2; }
  void reset(const Task&, uint64_t) override {}
  int act_ahead() const override { return ahead_; }
  std::vector<Action> act(const std::vector<const Observation*>& h) override {
    return chunk_from(h.back()->step, 0);
  }
  void begin_act(const std::vector<const Observation*>& h) override {
    begun_at.push_back(h.back()->step);
  }
  std::vector<Action> finish_act(int executed) override {
    finished_with.push_back(executed);
    return chunk_from(begun_at.back(), executed);
  }
  static double code(int step) { return 1e-3 * step; }
  std::vector<int> begun_at, finished_with;

 private:
  std::vector<Action> chunk_from(int step, int skip) const {
    std::vector<Action> c;
    for (int i = skip; i < skip + 8; ++i) c.push_back(Action{0, 0, 0, code(step + i)});
    return c;
  }
  int ahead_;
};

// The overlap rule of Policy::act_ahead: the next chunk is begun when `ahead` actions remain,
// and each executed action is the one predicted for its step (none skipped, none repeated).
TEST(sim_runner, ActingAheadBeginsEarlyAndExecutesEachStepsOwnAction) {
  auto task = load_task("reach");
  Env env(task);
  AheadPolicy p(3);
  EpisodeOptions eo;
  eo.max_steps = 40;
  EpisodeRecord rec;
  const auto r = run_episode(env, p, eo, &rec);
  ASSERT_EQ(rec.actions.size(), 40u);
  for (int t = 0; t < 40; ++t) EXPECT_DOUBLE_EQ(rec.actions[t][3], AheadPolicy::code(t)) << t;
  // act() at step 0, then a chunk begun at steps 5, 13, 21, 29 (3 actions before each edge);
  // none at 37: its chunk would start at step 40, past the episode.
  EXPECT_EQ(p.begun_at, (std::vector<int>{5, 13, 21, 29}));
  EXPECT_EQ(p.finished_with, (std::vector<int>{3, 3, 3, 3}));
  EXPECT_EQ(r.chunks, 5);
}

// Paced as a controller runs, a policy that answers within the acting-ahead window costs the
// loop nothing at chunk edges; one that acts only when asked costs it its latency each time.
class SlowPolicy : public AheadPolicy {
 public:
  using AheadPolicy::AheadPolicy;
  std::vector<Action> act(const std::vector<const Observation*>& h) override {
    std::this_thread::sleep_for(std::chrono::milliseconds(30));
    return AheadPolicy::act(h);
  }
  void begin_act(const std::vector<const Observation*>& h) override {
    ready_at = std::chrono::steady_clock::now() + std::chrono::milliseconds(30);
    AheadPolicy::begin_act(h);
  }
  std::vector<Action> finish_act(int executed) override {
    std::this_thread::sleep_until(ready_at);
    return AheadPolicy::finish_act(executed);
  }
  std::chrono::steady_clock::time_point ready_at;
};

TEST(sim_runner, ActingAheadHidesThePolicysLatencyFromAPacedLoop) {
  auto task = load_task("reach");
  Env env(task);
  EpisodeOptions eo;
  eo.max_steps = 33;
  eo.control_period_s = 0.02;  // 3 steps ahead = 60 ms > the 30 ms a chunk takes
  SlowPolicy sync(0), ahead(3);
  const auto a = run_episode(env, sync, eo), b = run_episode(env, ahead, eo);
  ASSERT_EQ(a.chunks, 5);
  ASSERT_EQ(b.chunks, 5);
  EXPECT_GT(a.act_wait_seconds / 4, 0.025);  // each later chunk waited its 30 ms
  EXPECT_LT(b.act_wait_seconds / 4, 0.005) << "per later chunk";
  EXPECT_GT(b.first_act_wait_seconds, 0.025);  // the first one cannot be hidden
}

TEST(sim_runner, ParallelResultsEqualSerialOnes) {
  auto task = load_task("push");
  std::vector<uint64_t> seeds = {0, 1, 2, 3, 4, 5};
  BatchOptions one, two;
  one.threads = 1;
  two.threads = 2;
  one.record = two.record = true;
  std::vector<EpisodeRecord> r1, r2;
  auto f = [] { return std::make_unique<ScriptedPolicy>("mixed"); };
  auto a = run_episodes(task, f, seeds, one, &r1);
  auto b = run_episodes(task, f, seeds, two, &r2);
  for (size_t i = 0; i < seeds.size(); ++i) {
    EXPECT_EQ(a[i].seed, seeds[i]);
    EXPECT_EQ(a[i].tag, b[i].tag);
    EXPECT_EQ(a[i].length, b[i].length);
    EXPECT_EQ(r1[i].states, r2[i].states) << "seed " << seeds[i];
  }
}

TEST(sim_collect, WritesAReplayableMultimodalDataset) {
  auto task = load_task("drawer-close");
  const auto path = (std::filesystem::temp_directory_path() /
                     ("fdp_collect_" + std::to_string(::getpid()) + ".hdf5"))
                        .string();
  CollectOptions o;
  o.episodes = 6;
  o.seed = 100;
  o.threads = 2;
  o.width = o.height = 24;
  int calls = 0;
  o.progress = [&](int done, int wanted) {
    EXPECT_EQ(wanted, 6);
    EXPECT_EQ(done, ++calls);
  };
  auto sum = collect(task, path, o);
  EXPECT_EQ(sum.demos, 6);
  EXPECT_EQ(calls, 6);
  EXPECT_GE(sum.per_strategy.size(), 2u) << "6 mixed demos should use several strategies";
  data::DatasetReader r(path);
  ASSERT_EQ(r.demos().size(), 6u);
  auto train = r.mask("train"), valid = r.mask("valid");
  EXPECT_EQ(train.size() + valid.size(), 6u);
  EXPECT_EQ(valid.size(), 1u);
  EXPECT_NE(r.env_args().find("drawer-close"), std::string::npos);
  for (const auto& name : r.demos()) {
    data::Demo d = r.read(name);
    EXPECT_EQ(d.task, "drawer-close");
    EXPECT_EQ(d.task_id, task->task_id());
    EXPECT_GE(d.seed, 100);
    ASSERT_NE(d.find_obs("agentview_image"), nullptr);
    EXPECT_EQ(d.find_obs("agentview_image")->shape,
              (std::vector<size_t>{d.num_samples(), 24, 24, 3}));
    EXPECT_EQ(d.find_obs("hand_pos")->shape, (std::vector<size_t>{d.num_samples(), 3}));
    EXPECT_EQ(d.rewards.f.back(), 1.0);
    EXPECT_EQ(d.dones.u8.back(), 1);
    // Re-simulate from the stored states and actions: reproduces bit for bit.
    const size_t S = d.states.row_size(), T = d.num_samples();
    std::vector<std::vector<double>> states;
    std::vector<Action> actions;
    for (size_t t = 0; t < T; ++t) {
      states.emplace_back(d.states.f.begin() + t * S, d.states.f.begin() + (t + 1) * S);
      Action a;
      std::copy_n(d.actions.f.begin() + t * kActionDim, kActionDim, a.begin());
      actions.push_back(a);
    }
    Env env(task);
    auto rep = replay_episode(env, states, actions);
    EXPECT_TRUE(rep.bitwise_equal) << name;
    EXPECT_TRUE(rep.success) << name;
  }
  std::filesystem::remove(path);
}

}  // namespace
}  // namespace fdp::sim

namespace fdp::sim {
namespace {

TEST(sim_vec_env, LockstepEqualsSeparateEnvironments) {
  auto task = load_task("pick-place");
  VecEnv envs(task, 3, 2);
  auto obs = envs.reset(40);
  std::vector<ScriptedPolicy> policies(3, ScriptedPolicy("mixed"));
  for (int i = 0; i < 3; ++i) policies[i].reset(*task, 40 + i);
  std::vector<std::vector<std::array<double, kObsDim>>> traj(3);
  while (!envs.all_done()) {
    std::vector<Action> acts;
    for (int i = 0; i < 3; ++i) acts.push_back(policies[i].act({&obs[i]})[0]);
    auto res = envs.step(acts);
    for (int i = 0; i < 3; ++i) {
      obs[i] = res[i].obs;
      traj[i].push_back(obs[i].low_dim);
    }
  }
  for (int i = 0; i < 3; ++i) {
    EXPECT_TRUE(envs.env(i).succeeded());
    // The same episode run alone.
    Env alone(task);
    ScriptedPolicy p("mixed");
    EpisodeOptions eo;
    eo.seed = 40 + i;
    EpisodeRecord rec;
    run_episode(alone, p, eo, &rec);
    ASSERT_EQ(rec.obs.size(), traj[i].size());
    for (size_t t = 1; t < rec.obs.size(); ++t)
      ASSERT_EQ(rec.obs[t], traj[i][t - 1]) << i << " " << t;
  }
  EXPECT_THROW(envs.step({}), InputError);
}

}  // namespace
}  // namespace fdp::sim

namespace fdp::sim {
namespace {

// The learner's path: collected files of two tasks -> one sequence sampler.
TEST(sim_collect, CollectedFilesFeedTheSequenceSampler) {
  std::vector<std::string> files;
  std::set<int> ids;
  for (const char* name : {"reach", "window-open"}) {
    auto task = load_task(name);
    ids.insert(task->task_id());
    files.push_back((std::filesystem::temp_directory_path() /
                     (std::string("fdp_sampler_") + name + std::to_string(::getpid()) + ".hdf5"))
                        .string());
    CollectOptions o;
    o.episodes = 3;
    o.valid_fraction = 0;
    collect(task, files.back(), o);
  }
  data::SequenceSampler s(files, {});
  EXPECT_EQ(s.obs_dim(), kObsDim);
  EXPECT_EQ(s.action_dim(), kActionDim);
  EXPECT_EQ(s.num_episodes(), 6);
  std::set<int> seen;
  for (size_t i = 0; i < s.size(); ++i) seen.insert(s.get(i).task_id);
  EXPECT_EQ(seen, ids);
  // The first window of the first demo: two copies of its first observation, whose hand position
  // is the scene's start pose, and actions that are absolute targets near the hand.
  data::Window w = s.get(0);
  ASSERT_EQ(w.obs.size(), 2u * kObsDim);
  EXPECT_FLOAT_EQ(w.obs[0], 0.0f);
  EXPECT_FLOAT_EQ(w.obs[1], 0.4f);
  EXPECT_FLOAT_EQ(w.obs[2], 0.25f);
  EXPECT_EQ(std::vector<float>(w.obs.begin(), w.obs.begin() + kObsDim),
            std::vector<float>(w.obs.begin() + kObsDim, w.obs.end()));
  ASSERT_EQ(w.actions.size(), 16u * kActionDim);
  EXPECT_NEAR(w.actions[1], 0.4, 0.05);
  for (const auto& f : files) std::filesystem::remove(f);
}

}  // namespace
}  // namespace fdp::sim

namespace fdp::sim {
namespace {

class HoldPolicy : public Policy {
 public:
  std::string name() const override { return "hold"; }
  void reset(const Task&, uint64_t) override {}
  std::vector<Action> act(const std::vector<const Observation*>& h) override {
    const auto& o = h.back()->low_dim;
    return {Action{o[0], o[1], o[2], -1}};
  }
};

TEST(sim_evaluate, ReportsSuccessLengthsAndJson) {
  std::vector<std::shared_ptr<const Task>> tasks = {load_task("reach"), load_task("button-press")};
  EvalOptions eo;
  eo.episodes = 3;
  eo.seed = 20;
  auto scripted = evaluate(
      tasks, [] { return std::make_unique<ScriptedPolicy>("mixed"); }, eo);
  ASSERT_EQ(scripted.tasks.size(), 2u);
  EXPECT_EQ(scripted.successes(), 6);
  EXPECT_EQ(scripted.episodes(), 6);
  EXPECT_EQ(scripted.tasks[0].episodes[2].seed, 22u);
  // Mean steps count a successful episode up to its first success.
  const double scripted_steps = to_report(scripted).tasks[1].mean_steps;
  EXPECT_GT(scripted_steps, 10);
  EXPECT_LT(scripted_steps, tasks[1]->max_steps());
  eo.policy_name = "hold";
  auto hold = evaluate(
      tasks, [] { return std::make_unique<HoldPolicy>(); }, eo);
  EXPECT_EQ(hold.successes(), 0);
  EXPECT_DOUBLE_EQ(to_report(hold).tasks[0].mean_steps, tasks[0]->max_steps());
  const auto js = report::to_json(to_report(hold));
  EXPECT_EQ(js["policy"], "hold");
  EXPECT_EQ(js["tasks"][1]["task"], "button-press");
  EXPECT_EQ(js["success_rate"], 0.0);
  EXPECT_EQ(js["tasks"][0]["mean_steps"], double(tasks[0]->max_steps()));
}

}  // namespace
}  // namespace fdp::sim

namespace fdp::sim {
namespace {

// An image policy: sees rendered observations of the configured size.
class ImagePolicy : public Policy {
 public:
  std::string name() const override { return "image"; }
  bool wants_images() const override { return true; }
  void reset(const Task&, uint64_t) override {}
  std::vector<Action> act(const std::vector<const Observation*>& h) override {
    sizes.push_back(h.back()->rgb.size());
    widths.push_back(h.back()->width);
    const auto& o = h.back()->low_dim;
    return std::vector<Action>(4, Action{o[0], o[1], o[2], -1});
  }
  std::vector<size_t> sizes;
  std::vector<int> widths;
};

TEST(sim_runner, ImagePoliciesGetRenderedObservations) {
  auto task = load_task("reach");
  Env env(task);
  ImagePolicy p;
  EpisodeOptions eo;
  eo.max_steps = 12;
  EXPECT_THROW(run_episode(env, p, eo), InputError) << "no renderer for an image policy";
  Renderer r(task->model(), 40, 30);
  eo.renderer = &r;
  eo.camera_id = task->camera("top");
  EpisodeRecord rec;
  run_episode(env, p, eo, &rec);
  ASSERT_EQ(p.sizes.size(), 3u);  // 12 steps / chunks of 4
  for (size_t s : p.sizes) EXPECT_EQ(s, 40u * 30u * 3u);
  EXPECT_EQ(p.widths[0], 40);
  EXPECT_EQ(rec.images.size(), 12u * 40u * 30u * 3u);
  EXPECT_THROW(task->camera("nope"), InputError);
}

}  // namespace
}  // namespace fdp::sim
