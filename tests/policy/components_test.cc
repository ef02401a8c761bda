// Stacked components: one batched evaluation of K components equals K separate evaluations.
#include <gtest/gtest.h>

#include "policy/components/component_stack.h"
#include "policy/components/moe_mlp_stack.h"
#include "policy/config.h"
#include "policy/model.h"
#include "policy/nn/stacked_layers.h"
#include "policy/policy.h"
#include "policy/toy_task.h"

#include <ATen/CPUGeneratorImpl.h>

namespace fdp::policy {
namespace {

pb::ComponentConfig mlp(int width) {
  pb::ComponentConfig c;
  c.mutable_mlp()->set_width(width);
  c.mutable_mlp()->set_depth(2);
  c.mutable_mlp()->set_step_embed_dim(16);
  return c;
}

pb::ComponentConfig unet() {
  pb::ComponentConfig c;
  auto* u = c.mutable_unet1d();
  u->add_down_dims(16);
  u->add_down_dims(32);
  u->add_down_dims(64);
  u->set_step_embed_dim(16);
  return c;
}

void expect_stack_equals_singles(const pb::ComponentConfig& config) {
  torch::manual_seed(3);
  const ComponentShape shape{16, 3, 10};
  const int64_t k = 4, b = 5;
  auto stack = make_component_stack(config, shape, k);
  auto x = torch::randn({b, 16, 3});
  auto t = torch::randint(100, {b}, torch::kInt64);
  auto c = torch::randn({b, 10});
  auto together = stack->forward(x, t, c);
  ASSERT_EQ(together.sizes(), (std::vector<int64_t>{k, b, 16, 3}));
  for (int64_t i = 0; i < k; ++i) {
    auto single = make_component_stack(config, shape, 1);
    single->load_row(0, stack->row_parameters(i), "test");
    auto alone = single->forward(x, t, c);
    EXPECT_TRUE(torch::allclose(alone[0], together[i], 1e-4, 1e-5))
        << architecture_name(config) << " component " << i << " max diff "
        << (alone[0] - together[i]).abs().max().item<float>();
  }
  // A selected subset, in a different order, equals the matching rows.
  auto sub = stack->select({3, 1});
  auto picked = sub->forward(x, t, c);
  EXPECT_TRUE(torch::allclose(picked[0], together[3], 1e-4, 1e-5));
  EXPECT_TRUE(torch::allclose(picked[1], together[1], 1e-4, 1e-5));
}

pb::ComponentConfig moe(int width, int experts, int top_k) {
  pb::ComponentConfig c;
  auto* m = c.mutable_moe_mlp();
  m->set_width(width);
  m->set_depth(2);
  m->set_step_embed_dim(16);
  m->set_experts(experts);
  m->set_top_k(top_k);
  return c;
}

// Copies an mlp stack's parameters into a moe_mlp stack of the same width: the shared layers
// by name, and each block's fc1/fc2 into expert `expert` (every expert when it is -1).
void load_mlp_into_moe(ComponentStack& moe_stack, const ComponentStack& mlp_stack, int expert) {
  torch::NoGradGuard no_grad;
  auto src = mlp_stack.named_parameters(true);
  int copied = 0;
  for (auto& dst : moe_stack.named_parameters(true)) {
    if (!src.contains(dst.key())) continue;  // the gates
    const auto& from = src[dst.key()];
    if (dst.value().dim() == from.dim()) {
      dst.value().copy_(from);
    } else if (expert < 0) {
      dst.value().copy_(from.unsqueeze(1).expand_as(dst.value()));
    } else {
      dst.value().select(1, expert).copy_(from);
    }
    ++copied;
  }
  ASSERT_EQ(copied, static_cast<int>(src.size())) << "every mlp parameter has a moe counterpart";
}

TEST(ComponentStack, MlpStackEqualsSeparateComponents) { expect_stack_equals_singles(mlp(32)); }
TEST(ComponentStack, MoeMlpStackEqualsSeparateComponents) {
  expect_stack_equals_singles(moe(32, 3, 0));
  expect_stack_equals_singles(moe(32, 3, 2));
}

// Gates sum to one: experts that are all the same network make the MoE that network, whatever
// the gates (dense, or any top-k), which checks the trunk against MlpStack's independently.
TEST(ComponentStack, MoeOfIdenticalExpertsIsTheirMlp) {
  torch::manual_seed(11);
  const ComponentShape shape{16, 3, 10};
  auto x = torch::randn({5, 16, 3});
  auto t = torch::randint(100, {5}, torch::kInt64);
  auto c = torch::randn({5, 10});
  auto mlp_stack = make_component_stack(mlp(32), shape, 2);
  const auto expected = mlp_stack->forward(x, t, c);
  for (int top_k : {0, 1, 2}) {
    auto moe_stack = make_component_stack(moe(32, 3, top_k), shape, 2);
    load_mlp_into_moe(*moe_stack, *mlp_stack, -1);
    const auto got = moe_stack->forward(x, t, c);
    EXPECT_TRUE(torch::allclose(got, expected, 1e-4, 1e-5))
        << "top_k " << top_k << " max diff " << (got - expected).abs().max().item<float>();
  }
}

// Top-1 with a gate that prefers one expert for every input is exactly that expert's network,
// while the other experts (different weights) would give another answer.
TEST(ComponentStack, MoeTopOneRoutesEachBlockToOneExpert) {
  torch::manual_seed(12);
  const ComponentShape shape{16, 3, 10};
  auto x = torch::randn({4, 16, 3});
  auto t = torch::randint(100, {4}, torch::kInt64);
  auto c = torch::randn({4, 10});
  auto moe_stack = make_component_stack(moe(32, 3, 1), shape, 1);
  auto* typed = dynamic_cast<MoeMlpStack*>(moe_stack.get());
  ASSERT_NE(typed, nullptr);
  auto expert1 = make_component_stack(mlp(32), shape, 1);
  load_mlp_into_moe(*moe_stack, *expert1, 1);
  {
    torch::NoGradGuard no_grad;
    for (auto& p : moe_stack->named_parameters(true)) {
      if (p.key().find("_gate.") == std::string::npos) continue;
      p.value().zero_();
      if (p.key().find("bias") != std::string::npos) p.value().select(2, 1).fill_(3.0f);
    }
  }
  for (const auto& g : typed->gates(t, c)) {
    EXPECT_TRUE(torch::equal(g.select(2, 1), torch::ones({1, 4}))) << g;
  }
  const auto expected = expert1->forward(x, t, c);
  EXPECT_TRUE(torch::allclose(moe_stack->forward(x, t, c), expected, 1e-4, 1e-5));
  // Dense gating of the same weights mixes in experts 0 and 2, which differ.
  auto dense = make_component_stack(moe(32, 3, 0), shape, 1);
  {
    torch::NoGradGuard no_grad;
    auto src = moe_stack->named_parameters(true);
    for (auto& p : dense->named_parameters(true)) p.value().copy_(src[p.key()]);
  }
  EXPECT_GT((dense->forward(x, t, c) - expected).abs().max().item<float>(), 1e-3);
}
TEST(ComponentStack, Unet1dStackEqualsSeparateComponents) { expect_stack_equals_singles(unet()); }

TEST(ComponentStack, Unet1dHasDiffusionPolicyStructure) {
  auto stack = make_component_stack(unet(), {16, 2, 8}, 1);
  std::vector<std::string> names;
  for (const auto& p : stack->named_parameters()) names.push_back(p.key());
  auto has = [&](const std::string& n) {
    return std::find(names.begin(), names.end(), n) != names.end();
  };
  // Two residual blocks per level, downsampling on all but the last, upsampling on every
  // up level, FiLM on each residual block, 1x1 residual conv when channels change.
  EXPECT_TRUE(has("down0_res0_film.weight"));
  EXPECT_TRUE(has("down0_res0_residual.weight"));
  EXPECT_FALSE(has("down0_res1_residual.weight"));
  EXPECT_TRUE(has("down1_downsample.weight"));
  EXPECT_FALSE(has("down2_downsample.weight"));
  EXPECT_TRUE(has("up0_upsample.weight"));
  EXPECT_TRUE(has("up1_upsample.weight"));
  EXPECT_FALSE(has("up2_res0_film.weight"));
  EXPECT_TRUE(has("mid1_block1_conv.weight"));
  EXPECT_THROW(make_component_stack(unet(), {10, 2, 8}, 1), std::exception);  // 10 % 4 != 0
}

TEST(PolicyModel, HeterogeneousComponentsGroupByArchitecture) {
  auto config = default_low_dim_config(3, 2, 1);
  config.clear_components();
  *config.add_components() = mlp(32);
  *config.add_components() = unet();
  *config.add_components() = mlp(32);
  *config.add_components() = mlp(64);
  PolicyModel model(config);
  ASSERT_EQ(model.groups().size(), 3u);
  EXPECT_EQ(model.groups()[0].members, (std::vector<int64_t>{0, 2}));
  EXPECT_EQ(model.slot(2).row, 1);
  torch::manual_seed(5);
  const auto x = torch::randn({2, 16, 2}), t = torch::tensor({3, 9}), c = torch::randn({2, 6});
  auto eps = model.eval_components(x, t, c);
  EXPECT_EQ(eps.sizes(), (std::vector<int64_t>{4, 2, 16, 2}));
  EXPECT_NE(architecture_hash(mlp(32), model.shape()), architecture_hash(mlp(64), model.shape()));
  // Each global index gets its own component's output (independently: a one-row stack of its
  // architecture loaded with its parameters), not its group's row order.
  for (int64_t i = 0; i < 4; ++i) {
    const auto slot = model.slot(i);
    auto single = make_component_stack(config.components(i), model.shape(), 1);
    single->load_row(0, model.groups()[slot.group].stack->row_parameters(slot.row), "test");
    auto alone = single->forward(x, t, c)[0];
    EXPECT_TRUE(torch::allclose(alone, eps[i], 1e-4, 1e-5))
        << "component " << i << " max diff " << (alone - eps[i]).abs().max().item<float>();
  }

  auto policy = Policy::from_config(config);
  Observation obs;
  obs.low_dim = torch::randn({3, 2, 3});
  auto r = policy.act(obs, 1, {.top_k = 2});
  EXPECT_EQ(r.actions.sizes(), (std::vector<int64_t>{3, 16, 2}));
  EXPECT_TRUE(torch::isfinite(r.actions).all().item<bool>());
  // Top-2 across the groups: per sample, the two largest router weights, renormalised.
  for (int64_t b = 0; b < 3; ++b) {
    auto [top, idx] = r.router_weights[b].topk(2);
    auto expected = torch::zeros({4});
    expected.index_put_({idx}, top / top.sum());
    EXPECT_TRUE(torch::allclose(r.weights[b], expected, 0, 1e-6))
        << "sample " << b << ": " << r.weights[b] << " vs " << expected;
  }
}

// Whole frames are centre-cropped; frames of the crop size (training batches, cropped by the
// data pipeline) are taken as they are; the encoder itself draws nothing at random, in training
// or not (a crop drawn from the global generator made resumed image runs diverge).
TEST(Encoder, ImageEncoderCentreCropsWholeFramesAndTakesCroppedOnes) {
  pb::EncoderConfig config;
  auto* im = config.mutable_image();
  im->set_height(20);
  im->set_width(20);
  im->set_crop_height(16);
  im->set_crop_width(16);
  im->add_conv_channels(8);
  im->set_keypoints(4);
  im->set_feature_dim(6);
  ObservationEncoder enc(config, 3, 2);
  EXPECT_EQ(enc->output_dim(), (3 + 6) * 2);
  auto state = torch::randn({2, 2, 3});
  auto image = torch::randint(255, {2, 2, 3, 20, 20}).to(torch::kUInt8);
  enc->eval();
  auto a = enc->forward(state, image, {});
  auto centre = image.narrow(3, 2, 16).narrow(4, 2, 16);
  EXPECT_TRUE(torch::allclose(a, enc->forward(state, centre, {}), 0, 1e-6));
  enc->train();
  EXPECT_TRUE(torch::allclose(a, enc->forward(state, image, {}), 0, 1e-6));
  auto corner = image.narrow(3, 0, 16).narrow(4, 4, 16);
  EXPECT_FALSE(torch::allclose(a, enc->forward(state, corner, {})));
  EXPECT_THROW(enc->forward(state, image.narrow(3, 0, 10), {}), std::exception);
  EXPECT_THROW(enc->forward(state, image.narrow(1, 0, 1), {}), std::exception);
  EXPECT_THROW(enc->forward(state, image[0], {}), std::exception);
}

}  // namespace
}  // namespace fdp::policy

namespace fdp::policy {
namespace {

TEST(StackedLinear, SmallBatchInferencePathEqualsBatchedMatmul) {
  torch::manual_seed(4);
  nn::StackedLinear lin(3, 17, 9);
  auto x = torch::randn({3, 2, 17});
  auto with_grad = lin(x).detach();
  torch::NoGradGuard ng;
  EXPECT_TRUE(torch::allclose(lin(x), with_grad, 1e-5, 1e-6));
  EXPECT_TRUE(torch::allclose(lin->forward_rows(x.narrow(2, 5, 12), 5, 12, false),
                              torch::bmm(x.narrow(2, 5, 12), lin->weight.narrow(1, 5, 12)), 1e-5,
                              1e-6));
}

TEST(ComponentStack, PreparedInferenceEqualsForwardAndSeesWeightChanges) {
  torch::manual_seed(5);
  pb::ComponentConfig config;
  config.mutable_mlp()->set_width(32);
  config.mutable_mlp()->set_step_embed_dim(16);
  auto stack = make_component_stack(config, {8, 2, 6}, 3);
  auto x = torch::randn({1, 8, 2});
  auto cond = torch::randn({1, 6});
  torch::NoGradGuard ng;
  auto cache = stack->prepare(cond);
  auto expected = stack->forward(x, torch::full({1}, 40, torch::kInt64), cond);
  EXPECT_TRUE(
      torch::allclose(stack->forward_prepared(x, 40, cond, cache.get()), expected, 1e-5, 1e-6));
  // Weights change in place (as training or streaming does): the per-timestep cache must not
  // serve the old weights.
  for (auto& p : stack->parameters()) p.add_(0.01);
  auto changed = stack->forward(x, torch::full({1}, 40, torch::kInt64), cond);
  auto fresh_cache = stack->prepare(cond);
  EXPECT_TRUE(torch::allclose(stack->forward_prepared(x, 40, cond, fresh_cache.get()), changed,
                              1e-5, 1e-6));
}

TEST(PolicyAct, PersistentScoreFunctionFollowsTraining) {
  auto policy = Policy::from_config(toy::config(3, 16));
  auto score = policy.score_function();
  auto obs = toy::observation(0.2, 1, policy.config());
  auto run = [&] {
    torch::NoGradGuard ng;
    auto cond = policy.encode(obs);
    auto plan = plan_components(policy.route(cond), 2, {}, true);  // top-2: a selected copy
    SeededNoise noise({3}, {1});
    return sample(policy.schedule(), SamplerKind::kDdim, 10, *score, cond, plan, noise, 4, 2);
  };
  auto before = run();
  EXPECT_TRUE(torch::allclose(before, policy.act(obs, 3, {.top_k = 2}).actions, 1e-5, 1e-6));
  auto gen = at::make_generator<at::CPUGeneratorImpl>(1);
  for (int i = 0; i < 3; ++i) policy.train_step(toy::sample_batch(policy.config(), 16, gen));
  auto after = run();
  EXPECT_FALSE(torch::allclose(before, after));
  EXPECT_TRUE(torch::allclose(after, policy.act(obs, 3, {.top_k = 2}).actions, 1e-5, 1e-6));
}

}  // namespace
}  // namespace fdp::policy
