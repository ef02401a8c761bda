// Adapting to tasks the base never saw: the task table grows to the new id, the new rows train
// in every mode (even with the encoder frozen), and everything the base had stays bitwise equal.
#include <gtest/gtest.h>

#include <ATen/CPUGeneratorImpl.h>

#include "common/error.h"
#include "policy/model.h"
#include "policy/policy.h"
#include "policy/toy_task.h"

namespace fdp::policy {
namespace {

pb::PolicyConfig config_with_tasks(int tasks) {
  auto c = toy::config(2, 32);
  c.mutable_encoder()->mutable_low_dim()->set_num_tasks(tasks);
  c.mutable_encoder()->mutable_low_dim()->add_hidden(8);
  c.mutable_train()->mutable_optimizer()->set_warmup_steps(0);
  c.mutable_train()->mutable_optimizer()->set_weight_decay(0.1);  // would move frozen rows
  return c;
}

TrainBatch batch_of_task(const pb::PolicyConfig& c, int64_t task, torch::Generator& gen) {
  auto b = toy::sample_batch(c, 16, gen);
  b.obs.task_id = torch::full({16}, task, torch::kInt64);
  return b;
}

std::map<std::string, torch::Tensor> encoder_of(PolicyModel& m) {
  std::map<std::string, torch::Tensor> out;
  for (const auto& [name, t] : m.module_parameters("encoder")) out[name] = t.detach().clone();
  return out;
}

class NewTasks : public ::testing::TestWithParam<AdaptMode> {};

TEST_P(NewTasks, TableGrowsAndOnlyTheNewRowsTrainWhereTheEncoderIsFrozen) {
  auto gen = at::make_generator<at::CPUGeneratorImpl>(3);
  auto policy = Policy::from_config(config_with_tasks(3));
  for (int i = 0; i < 5; ++i) policy.train_step(batch_of_task(policy.config(), i % 3, gen));
  const auto base = encoder_of(policy.trained_model());
  const auto base_ema = encoder_of(policy.inference_model());
  const auto& table0 = base.at("task_embedding.weight");
  ASSERT_EQ(table0.size(0), 3);

  AdaptOptions o;
  o.new_tasks = {5};  // beyond the table: rows 3..5 are added
  const auto report_before = policy.parameter_report();
  policy.adapt(GetParam(), o);
  EXPECT_EQ(policy.config().encoder().low_dim().num_tasks(), 6);
  auto grown = encoder_of(policy.trained_model());
  const auto& table = grown.at("task_embedding.weight");
  ASSERT_EQ(table.size(0), 6);
  EXPECT_TRUE(torch::equal(table.narrow(0, 0, 3), table0)) << "old rows changed by the growth";
  // New rows start as the mean of the old ones.
  EXPECT_TRUE(torch::allclose(table[5], table0.mean(0), 0, 1e-6));
  EXPECT_GT(policy.parameter_report().total, report_before.total);

  for (int i = 0; i < 20; ++i) policy.train_step(batch_of_task(policy.config(), 5, gen));
  const auto after = encoder_of(policy.trained_model());
  const auto after_ema = encoder_of(policy.inference_model());
  const auto& t = after.at("task_embedding.weight");
  EXPECT_FALSE(torch::equal(t[5], table[5])) << "the new task's row did not train";
  const bool frozen_encoder =
      GetParam() == AdaptMode::kRouter || GetParam() == AdaptMode::kNewComponent;
  // new-component+encoder trains the whole encoder: checked with the other encoder-training
  // modes by training_test's AdaptationModesTrainExactlyTheirParameters.
  if (frozen_encoder) {
    // Rows 0..4 (old tasks and unused new rows) and every other encoder tensor: bitwise equal,
    // in the trained and in the EMA weights.
    EXPECT_TRUE(torch::equal(t.narrow(0, 0, 5), table.narrow(0, 0, 5)));
    EXPECT_TRUE(torch::equal(after_ema.at("task_embedding.weight").narrow(0, 0, 3),
                             base_ema.at("task_embedding.weight")));
    for (const auto& [name, v] : base) {
      if (name == "task_embedding.weight") continue;
      EXPECT_TRUE(torch::equal(v, after.at(name))) << name << " moved with the encoder frozen";
      EXPECT_TRUE(torch::equal(base_ema.at(name), after_ema.at(name))) << name << " (EMA)";
    }
    // Trainable: exactly the router, the new component (new-component) and the new row.
    auto numel = [&](const std::string& module) {
      int64_t n = 0;
      for (const auto& [name, v] : policy.trained_model().module_parameters(module)) n += v.numel();
      return n;
    };
    int64_t expected = numel("router") + t.size(1);
    if (GetParam() == AdaptMode::kNewComponent) expected += numel("component.2");
    EXPECT_EQ(policy.parameter_report().trainable, expected);
  }
}

INSTANTIATE_TEST_SUITE_P(EveryMode, NewTasks,
                         ::testing::Values(AdaptMode::kRouter, AdaptMode::kRouterEncoder,
                                           AdaptMode::kNewComponent,
                                           AdaptMode::kNewComponentEncoder, AdaptMode::kFull));

TEST(NewTasksErrors, APolicyWithoutTaskEmbeddingCannotTakeNewTasks) {
  auto policy = Policy::from_config(config_with_tasks(0));
  AdaptOptions o;
  o.new_tasks = {1};
  EXPECT_THROW(policy.adapt(AdaptMode::kNewComponent, o), Error);
}

TEST(NewTasksErrors, KnownIdsInsideTheTableDoNotGrowIt) {
  auto policy = Policy::from_config(config_with_tasks(16));
  AdaptOptions o;
  o.new_tasks = {9};
  policy.adapt(AdaptMode::kRouter, o);
  EXPECT_EQ(policy.config().encoder().low_dim().num_tasks(), 16);
}

// New-task actions beyond the base normaliser's range widen the sampler's clip instead of being
// clipped at every denoising step; the normaliser (what the old components see) stays.
TEST(NewTaskActions, BeyondTheBaseRangeWidenTheClipNotTheNormaliser) {
  auto policy = Policy::from_config(config_with_tasks(3));
  const int64_t a = policy.config().action_dim();
  // Base actions span [-0.5, 0.5] in every dimension: scale 2, offset 0.
  auto base_actions = torch::stack({torch::full({a}, -0.5), torch::full({a}, 0.5)});
  policy.fit_normaliser(torch::randn({2, policy.config().obs_dim()}), base_actions);
  const auto scale = policy.inference_model().normaliser().action.scale.clone();
  ASSERT_DOUBLE_EQ(policy.config().scheduler().clip_range(), 1.0);
  // Inside the range: nothing changes.
  EXPECT_DOUBLE_EQ(policy.cover_actions(torch::full({3, a}, 0.25)), 1.0);
  // One new value at 0.8 maps to 1.6: the clip becomes 1.6, in the config and the schedule.
  auto fresh = torch::zeros({4, a});
  fresh[2][a - 1] = 0.8;
  EXPECT_NEAR(policy.cover_actions(fresh), 1.6, 1e-6);
  EXPECT_NEAR(policy.config().scheduler().clip_range(), 1.6, 1e-6);
  EXPECT_NEAR(policy.schedule().config().clip_range(), 1.6, 1e-6);
  EXPECT_TRUE(torch::equal(policy.inference_model().normaliser().action.scale, scale));
  // It never narrows, and it is saved with the checkpoint.
  EXPECT_NEAR(policy.cover_actions(torch::full({1, a}, 0.1)), 1.6, 1e-6);
  const auto path = testing::TempDir() + "/cover_actions.pb";
  policy.save(path);
  EXPECT_NEAR(Policy::load(path).schedule().config().clip_range(), 1.6, 1e-6);
  EXPECT_THROW(policy.cover_actions(torch::zeros({2, a + 1})), Error);
  EXPECT_NEAR(policy.action_reach(fresh), 1.6, 1e-6);
}

}  // namespace
}  // namespace fdp::policy
