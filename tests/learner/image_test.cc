// Image policies in process: demonstrations collected with rendered frames (real MuJoCo scene,
// OSMesa), trained through the sequence sampler's image path, evaluated in closed loop with the
// frames rendered at the config's size, and resumed bit for bit (the random crops come from the
// training generator).
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "learner/sim_policy.h"
#include "learner/train_job.h"
#include "policy/checkpoint.h"
#include "policy/policy.h"
#include "sim_worker/collect.h"
#include "sim_worker/suite.h"

namespace fdp::learner {
namespace {

namespace fs = std::filesystem;

constexpr int kSide = 16;

class ImageLearnerTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = fs::path(testing::TempDir()) / "image_learner_test";
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    sim::CollectOptions o;
    o.episodes = 4;
    o.seed = 5;
    o.threads = 1;
    o.valid_fraction = 0.25;
    o.width = o.height = kSide;
    sim::collect(sim::load_task("reach"), data(), o);
    // A small image FDP: K = 2, frames 16x16 cropped to 14x14, object poses ignored.
    std::ofstream(config()) << R"(
obs_dim: 22
action_dim: 4
encoder { image { height: 16 width: 16 crop_height: 14 crop_width: 14
                  conv_channels: [4, 8] conv_strides: [2, 1] keypoints: 4 feature_dim: 8 } }
components { mlp { width: 32 depth: 1 step_embed_dim: 16 } }
components { mlp { width: 32 depth: 1 step_embed_dim: 16 } }
train { batch_size: 8 optimizer { lr: 1e-3 encoder_lr: 1e-3 warmup_steps: 5 } }
normaliser { obs_min_range: 0.1 ignore_obs: [4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16, 17,
                                             18, 19, 20, 21] }
)";
  }
  static std::string data() { return (dir_ / "reach_images.hdf5").string(); }
  static std::string config() { return (dir_ / "image.pbtxt").string(); }
  static TrainOptions train_options(const std::string& out, int64_t steps) {
    TrainOptions o;
    o.data = {data()};
    o.config = config();
    o.out = out;
    o.steps = steps;
    o.checkpoint_every = 10;
    o.val_every = 1000;
    o.seed = 7;
    return o;
  }
  static fs::path dir_;
};
fs::path ImageLearnerTest::dir_;

policy::Observation observation(uint8_t fill) {
  policy::Observation obs;
  obs.low_dim = torch::zeros({1, 2, 22});
  obs.image = torch::full({1, 2, 3, kSide, kSide}, fill, torch::kUInt8);
  return obs;
}

TEST_F(ImageLearnerTest, TrainsOnFramesActsOnThemAndEvaluatesInClosedLoop) {
  const auto out = (dir_ / "trained.pb").string();
  const auto s = run_training(train_options(out, 30));
  EXPECT_EQ(s.steps, 30);
  EXPECT_TRUE(std::isfinite(s.final_loss));

  // The frames reach the actions: only the image differs between these two requests.
  auto policy = policy::Policy::load(out);
  auto dark = policy.act(observation(10), 3).actions;
  auto bright = policy.act(observation(240), 3).actions;
  EXPECT_FALSE(torch::allclose(dark, bright)) << "the image does not change the actions";
  // Without frames, or with frames of another size, it says what it needs.
  auto no_image = observation(0);
  no_image.image = torch::Tensor();
  EXPECT_THROW(policy.act(no_image, 3), std::exception);
  auto small = observation(0);
  small.image = small.image.narrow(3, 0, 8);
  EXPECT_THROW(policy.act(small, 3), std::exception);

  // Closed loop in process: every observation rendered at the config's 16x16.
  sim::EvalOptions eo;
  eo.episodes = 1;
  eo.seed = 1000000;
  const auto report = evaluate_checkpoint(out, {sim::load_task("reach")}, eo, {}, false, {});
  ASSERT_EQ(report.tasks.size(), 1u);
  EXPECT_EQ(report.tasks[0].episodes.size(), 1u);
  EXPECT_GT(report.tasks[0].episodes[0].length, 0);
  EXPECT_NE(report.options.policy_detail.find("16x16 frames"), std::string::npos)
      << report.options.policy_detail;
}

// A 40-step image run stopped after its step-20 checkpoint and resumed ends where the
// uninterrupted one does. Before, the encoder cropped with LibTorch's global generator, which
// a new process restarts (here: which other work in the process moves).
TEST_F(ImageLearnerTest, AResumedImageRunEqualsTheUninterruptedOne) {
  const auto whole = (dir_ / "whole.pb").string(), parts = (dir_ / "parts.pb").string();
  run_training(train_options(whole, 40));
  auto stopped = train_options(parts, 40);
  stopped.after_step = [](policy::Policy&, int64_t done) {
    if (done == 20) throw std::runtime_error("stopped");  // after the step-20 checkpoint
  };
  EXPECT_THROW(run_training(stopped), std::runtime_error);
  torch::randint(100, {1000});  // what else runs in a process moves the global generator
  auto resumed = train_options(parts, 40);
  resumed.resume = true;
  EXPECT_EQ(run_training(resumed).first_step, 20);
  auto a = policy::Policy::load(whole), b = policy::Policy::load(parts);
  auto obs = observation(128);
  EXPECT_TRUE(torch::equal(a.act(obs, 11).actions, b.act(obs, 11).actions));
}

// Router+encoder adaptation of an image policy trains the CNN and leaves every component bit for
// bit as it was.
TEST_F(ImageLearnerTest, RouterEncoderAdaptationTrainsTheCnnOnly) {
  const auto base = (dir_ / "base.pb").string(), adapted = (dir_ / "adapted.pb").string();
  run_training(train_options(base, 20));
  AdaptJobOptions a;
  a.from = base;
  a.mode = "router+encoder";
  a.train = train_options(adapted, 10);
  run_adaptation(a);
  const auto before = policy::checkpoint::read(base), after = policy::checkpoint::read(adapted);
  int cnn = 0, cnn_moved = 0;
  for (const auto& [name, t] : before.modules.at("encoder").tensors) {
    if (name.find("cnn") == std::string::npos) continue;
    ++cnn;
    for (const auto& [name2, t2] : after.modules.at("encoder").tensors)
      if (name2 == name && !torch::equal(t, t2)) ++cnn_moved;
  }
  EXPECT_GT(cnn, 0);
  EXPECT_GT(cnn_moved, 0) << "the CNN did not train";
  for (const char* m : {"component.0", "component.1"}) {
    const auto& x = before.modules.at(m).tensors;
    const auto& y = after.modules.at(m).tensors;
    ASSERT_EQ(x.size(), y.size()) << m;
    for (size_t i = 0; i < x.size(); ++i)
      EXPECT_TRUE(torch::equal(x[i].second, y[i].second)) << m << " " << x[i].first;
  }
}

}  // namespace
}  // namespace fdp::learner
