// The learner on datasets collected from the task suite: training lowers validation MSE,
// offline and closed-loop evaluation run, and a run killed with SIGKILL resumes.
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <thread>

#include "common/error.h"
#include "common/json.h"
#include "learner/dataset_batches.h"
#include "learner/sim_policy.h"
#include "learner/train_job.h"
#include "policy/checkpoint.h"
#include "policy/config.h"
#include "policy/model.h"
#include "report/eval_report.h"
#include "sim_worker/collect.h"
#include "sim_worker/evaluate.h"
#include "sim_worker/suite.h"

namespace fdp::learner {
namespace {

namespace fs = std::filesystem;

class LearnerTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = fs::path(testing::TempDir()) / "learner_test";
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    for (const char* task : {"reach", "button-press"}) {
      sim::CollectOptions o;
      o.episodes = 12;
      o.seed = 5;
      o.threads = 1;
      o.valid_fraction = 0.25;
      sim::collect(sim::load_task(task), (dir_ / (std::string(task) + ".hdf5")).string(), o);
    }
  }
  static std::vector<std::string> files() {
    return {(dir_ / "reach.hdf5").string(), (dir_ / "button-press.hdf5").string()};
  }
  static fs::path dir_;
};
fs::path LearnerTest::dir_;

// Every shipped config builds a policy, and the multitask experiment's three arms hold the
// parameter budget their comments claim (within 1% of FDP K=4's).
TEST(ShippedConfigs, EveryConfigBuildsAndTheBaselinesShareTheBudget) {
  const std::filesystem::path dir = std::string(FDP_SOURCE_DIR) + "/learner/configs";
  std::map<std::string, int64_t> params;
  for (const auto& entry : std::filesystem::directory_iterator(dir)) {
    if (entry.path().extension() != ".pbtxt") continue;
    auto policy = policy::Policy::from_config(policy::load_config(entry.path().string()));
    params[entry.path().stem().string()] = policy.inference_model().parameter_count();
  }
  ASSERT_TRUE(params.count("fdp_k4") && params.count("dp") && params.count("moe"));
  const double budget = static_cast<double>(params["fdp_k4"]);
  EXPECT_NEAR(params["dp"] / budget, 1.0, 0.01) << params["dp"] << " vs " << budget;
  EXPECT_NEAR(params["moe"] / budget, 1.0, 0.01) << params["moe"] << " vs " << budget;
}

TEST_F(LearnerTest, TrainingLowersValidationMseAndEvaluates) {
  TrainOptions o;
  o.data = files();
  o.out = (dir_ / "trained.pb").string();
  o.steps = 1200;
  o.val_every = 200;
  o.metrics = (dir_ / "metrics.jsonl").string();
  // The built-in default (DP's long-run optimiser settings) for these datasets...
  auto config = training_config(o);
  EXPECT_EQ(config.components_size(), 4);
  EXPECT_EQ(config.obs_dim(), 22);
  EXPECT_GE(config.encoder().low_dim().num_tasks(), 2);  // two tasks: task embedding on
  // ...but the CI-sized shipped config for a run of a few hundred steps.
  o.config = std::string(FDP_SOURCE_DIR) + "/learner/configs/fdp_k4_ci.pbtxt";
  auto s = run_training(o);
  EXPECT_EQ(s.steps, 1200);
  // Noise-prediction MSE starts near 1 (an untrained predictor) and must at least halve.
  EXPECT_GT(s.first_val_mse, 0);
  EXPECT_LT(s.last_val_mse, 0.5 * s.first_val_mse) << s.first_val_mse << " -> " << s.last_val_mse;
  std::ifstream metrics(o.metrics);
  int lines = 0;
  for (std::string line; std::getline(metrics, line);)
    lines += line.find("\"step\"") != std::string::npos;
  EXPECT_GE(lines, 6);

  // Action MSE on held-out windows against the same config after one step.
  auto off = evaluate_offline(o.out, files(), 128, 0);
  TrainOptions untrained = o;
  untrained.out = (dir_ / "untrained.pb").string();
  untrained.steps = 1;
  untrained.metrics.clear();
  run_training(untrained);
  auto base = evaluate_offline(untrained.out, files(), 128, 0);
  EXPECT_EQ(off.windows, 128u);
  EXPECT_TRUE(std::isfinite(off.mse_chunk));
  EXPECT_LT(off.mse_executed, 0.5 * base.mse_executed)
      << off.mse_executed << " vs untrained " << base.mse_executed;

  // Closed loop: `fdp_learner eval` reports, episode by episode, what an evaluation of the same
  // checkpoint in this process gives for the same seeds, and its counts add up.
  const int episodes = 3;
  const uint64_t seed = 40;
  const std::string cmd = std::string(FDP_LEARNER_BIN) + " eval --checkpoint " + o.out +
                          " --task reach --episodes " + std::to_string(episodes) + " --seed " +
                          std::to_string(seed) + " --json " + (dir_ / "eval.json").string() +
                          " > " + (dir_ / "eval.txt").string() + " 2>&1";
  ASSERT_EQ(std::system(cmd.c_str()), 0) << cmd;

  auto shared = std::make_shared<policy::Policy>(policy::Policy::load(o.out));
  sim::EvalOptions eo;
  eo.episodes = episodes;
  eo.seed = seed;
  eo.threads = 1;
  const auto local = sim::evaluate(
      {sim::load_task("reach")},
      [&] { return std::make_unique<InProcessPolicy>(shared, o.out, policy::ActOptions{}); }, eo);
  ASSERT_EQ(local.tasks.size(), 1u);
  ASSERT_EQ(local.tasks[0].episodes.size(), size_t(episodes));

  std::map<uint64_t, report::Episode> reported;
  int reported_successes = 0;
  const auto file = report::read((dir_ / "eval.json").string());
  ASSERT_EQ(file.tasks.size(), 1u);
  EXPECT_EQ(file.tasks[0].task, "reach");
  EXPECT_EQ(file.evaluator, "fdp_learner eval");
  for (const auto& e : file.tasks[0].detail) {
    EXPECT_TRUE(reported.emplace(e.seed, e).second) << "seed reported twice: " << e.seed;
    reported_successes += e.success;
  }
  ASSERT_EQ(reported.size(), size_t(episodes));
  for (const auto& e : local.tasks[0].episodes) {
    SCOPED_TRACE("seed " + std::to_string(e.seed));
    ASSERT_TRUE(reported.count(e.seed));
    EXPECT_EQ(reported.at(e.seed).success, e.success);
    EXPECT_EQ(reported.at(e.seed).steps, e.success ? e.first_success_step : e.length);
  }
  EXPECT_EQ(reported.begin()->first, seed);
  EXPECT_EQ(reported.rbegin()->first, seed + episodes - 1);
  // The task's and the report's totals are the episodes' (one task here), in the file itself.
  const auto raw = json::read_file((dir_ / "eval.json").string(), "report");
  EXPECT_EQ(raw["tasks"][0]["successes"], reported_successes);
  EXPECT_EQ(raw["tasks"][0]["successes"], local.tasks[0].successes());
  EXPECT_NEAR(raw["success_rate"].get<double>(), double(reported_successes) / episodes, 1e-9);
  EXPECT_EQ(raw["successes"], reported_successes);
  EXPECT_EQ(raw["episodes"], episodes);
}

TEST_F(LearnerTest, NewComponentAdaptationKeepsOldComponentsBitwise) {
  TrainOptions base;
  base.data = {files()[0]};
  base.out = (dir_ / "base.pb").string();
  base.config = std::string(FDP_SOURCE_DIR) + "/learner/configs/fdp_k4_ci.pbtxt";
  base.steps = 60;
  base.val_every = 1000;
  run_training(base);

  AdaptJobOptions a;
  a.from = base.out;
  a.mode = "new-component";
  a.train.data = {files()[1]};
  a.train.out = (dir_ / "adapted.pb").string();
  a.train.steps = 40;
  a.train.val_every = 1000;
  auto s = run_adaptation(a);
  EXPECT_EQ(s.components, 5);
  EXPECT_GT(s.trainable, 0);
  EXPECT_LT(double(s.trainable) / s.total, 0.5);
  EXPECT_EQ(s.train.steps, 100);

  auto before = policy::checkpoint::read(base.out);
  auto after = policy::checkpoint::read(a.train.out);
  EXPECT_EQ(after.header.config().components_size(), 5);
  // button-press (task id 9) is new to the base: its row of the task table trains, every
  // other row and every other encoder tensor stays as it was.
  const int64_t new_task = 9;
  for (const char* m :
       {"component.0", "component.3", "train/component.1", "encoder", "normaliser"}) {
    const auto& x = before.at(m).tensors;
    const auto& y = after.at(m).tensors;
    ASSERT_EQ(x.size(), y.size()) << m;
    ASSERT_FALSE(x.empty()) << m;
    for (size_t i = 0; i < x.size(); ++i) {
      if (std::string(m) == "encoder" && x[i].first == "task_embedding.weight") {
        auto keep = torch::ones({x[i].second.size(0)}, torch::kBool);
        keep[new_task] = false;
        EXPECT_TRUE(torch::equal(x[i].second.index({keep}), y[i].second.index({keep})));
        EXPECT_FALSE(torch::equal(x[i].second[new_task], y[i].second[new_task]))
            << "the new task's embedding row did not train";
        continue;
      }
      EXPECT_TRUE(torch::equal(x[i].second, y[i].second)) << m << " " << x[i].first;
    }
  }
  EXPECT_TRUE(after.at("component.2").frozen);
  EXPECT_FALSE(after.at("component.4").frozen);
  EXPECT_EQ(after.at("component.1").param_version, before.at("component.1").param_version);
  EXPECT_FALSE(torch::equal(before.at("router").tensors[2].second,
                            after.at("router").tensors[2].second.narrow(0, 0, 4)));
}

// The LR schedule spans each run's own --steps: a config whose total_steps is shorter than the
// run, and an adaptation that starts past the base's schedule, still train (both ran at lr 0).
TEST_F(LearnerTest, ScheduleSpansTheRunAndRestartsForAdaptation) {
  auto config =
      policy::load_config(std::string(FDP_SOURCE_DIR) + "/learner/configs/fdp_k4_ci.pbtxt");
  config.mutable_train()->mutable_optimizer()->set_total_steps(40);
  config.mutable_train()->mutable_optimizer()->set_warmup_steps(10);
  const std::string cfg = (dir_ / "short_schedule.pbtxt").string();
  {
    std::ofstream out(cfg);
    out << config.DebugString();
  }
  auto lr_at = [](const std::string& metrics, int64_t step) {
    std::ifstream in(metrics);
    for (std::string line; std::getline(in, line);) {
      const auto j = json::parse(line, metrics);
      if (j["step"] == step) return j["lr"].get<double>();
    }
    return -1.0;
  };
  TrainOptions base;
  base.data = {files()[0]};
  base.out = (dir_ / "schedule_base.pb").string();
  base.config = cfg;
  base.steps = 100;
  base.val_every = 1000;
  base.metrics = (dir_ / "schedule_base.jsonl").string();
  run_training(base);
  EXPECT_GT(lr_at(base.metrics, 50), 0.0) << "training stopped learning at the config's 40 steps";

  AdaptJobOptions a;
  a.from = base.out;
  a.mode = "new-component";
  a.train.data = {files()[1]};
  a.train.out = (dir_ / "schedule_adapted.pb").string();
  a.train.steps = 150;
  a.train.val_every = 150;
  a.train.metrics = (dir_ / "schedule_adapt.jsonl").string();
  auto s = run_adaptation(a);
  EXPECT_GT(lr_at(a.train.metrics, 150), 0.0);
  EXPECT_GT(lr_at(a.train.metrics, 200), 0.0);
  // The new task's noise-prediction error falls during the adaptation (at lr 0 it stayed put).
  EXPECT_LT(s.train.last_val_mse, 0.95 * s.train.first_val_mse)
      << s.train.first_val_mse << " -> " << s.train.last_val_mse;
}

TEST_F(LearnerTest, DimensionMismatchNamesBothSides) {
  TrainOptions o;
  o.data = files();
  o.out = (dir_ / "bad.pb").string();
  const std::string cfg = (dir_ / "bad.pbtxt").string();
  std::ofstream(cfg) << "obs_dim: 21 action_dim: 4 components { mlp {} }\n";
  o.config = cfg;
  try {
    run_training(o);
    FAIL() << "no error";
  } catch (const std::exception& e) {
    EXPECT_NE(std::string(e.what()).find("obs dim 22"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("21"), std::string::npos) << e.what();
  }
}

// Replay buffers: "PATH:N" takes only the first N demos of a file.
TEST_F(LearnerTest, DatasetSpecLimitsDemosPerFile) {
  auto config =
      policy::load_config(std::string(FDP_SOURCE_DIR) + "/learner/configs/fdp_k4_ci.pbtxt");
  const auto reach = files()[0], button = files()[1];
  const size_t all = DatasetBatches({reach}, config, "").size();
  const size_t two = DatasetBatches({reach + ":2"}, config, "").size();
  EXPECT_LT(two, all);
  EXPECT_GT(two, 0u);
  EXPECT_EQ(DatasetBatches({reach + ":1000"}, config, "").size(), all);
  EXPECT_EQ(DatasetBatches({reach + ":2", button}, config, "").size(),
            two + DatasetBatches({button}, config, "").size());
  auto specs = parse_dataset_specs({"/a/b.hdf5:5", "/c:d/e.hdf5"});
  EXPECT_EQ(specs.paths, (std::vector<std::string>{"/a/b.hdf5", "/c:d/e.hdf5"}));
  EXPECT_EQ(specs.max_demos.at("/a/b.hdf5"), 5);
  EXPECT_THROW(parse_dataset_specs({"/a/b.hdf5:0"}), InputError);
}

TEST_F(LearnerTest, ResumesAfterSigkillLosingAtMostOneCheckpointInterval) {
  const std::string out = (dir_ / "resume.pb").string();
  const std::string data = files()[0] + "," + files()[1];
  const std::string args = " train --data " + data + " --out " + out + " --config " +
                           FDP_SOURCE_DIR + "/learner/configs/fdp_k4_ci.pbtxt" +
                           " --steps 400 --checkpoint-every 50 --val-every 1000 --seed 3";
  // Built before the fork: the child of a threaded process must not allocate before exec.
  const std::string command = std::string("exec ") + FDP_LEARNER_BIN + args + " > /dev/null 2>&1";
  pid_t pid = fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) {
    execl("/bin/sh", "sh", "-c", command.c_str(), nullptr);
    _exit(127);
  }
  // Kill it once a checkpoint past step 100 exists.
  int64_t killed_after = -1;
  for (int i = 0; i < 1200 && killed_after < 0; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
    if (fs::exists(out)) {
      try {
        auto step = policy::checkpoint::read(out, {"router"}).header.train_step();
        if (step >= 100) killed_after = step;
      } catch (const std::exception&) {
      }
    }
  }
  ASSERT_GE(killed_after, 100) << "no checkpoint appeared";
  kill(pid, SIGKILL);
  int status = 0;
  waitpid(pid, &status, 0);
  ASSERT_TRUE(WIFSIGNALED(status));
  // The file on disk is a complete checkpoint (atomic writes), at most one interval behind.
  const auto on_disk = policy::checkpoint::read(out).header.train_step();
  EXPECT_GE(on_disk, killed_after);
  EXPECT_EQ(on_disk % 50, 0);

  TrainOptions o;
  o.data = files();
  o.out = out;
  o.steps = 400;
  o.checkpoint_every = 50;
  o.val_every = 1000;
  o.resume = true;
  o.config = std::string(FDP_SOURCE_DIR) + "/learner/configs/fdp_k4_ci.pbtxt";
  auto s = run_training(o);
  EXPECT_EQ(s.first_step, on_disk);
  EXPECT_EQ(s.steps, 400);
  EXPECT_EQ(policy::checkpoint::read(out).header.train_step(), 400);
}

}  // namespace
}  // namespace fdp::learner
