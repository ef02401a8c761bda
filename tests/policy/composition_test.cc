// Composition of component scores, top-k partial reconstruction, lesions, and the sampler.
#include <gtest/gtest.h>

#include <map>

#include "policy/diffusion/sampler.h"
#include "policy/policy.h"
#include "policy/toy_task.h"

namespace fdp::policy {
namespace {

TEST(Compose, EqualsHandComputedWeightedSum) {
  auto eps = torch::arange(3 * 2 * 1 * 2, torch::kFloat32).view({3, 2, 1, 2});
  auto w = torch::tensor({0.2f, 0.3f, 0.5f, 1.0f, 0.0f, -2.0f}).view({2, 3});
  auto out = compose(eps, w);
  for (int b = 0; b < 2; ++b) {
    for (int a = 0; a < 2; ++a) {
      float expected = 0;
      for (int i = 0; i < 3; ++i) expected += w[b][i].item<float>() * eps[i][b][0][a].item<float>();
      EXPECT_FLOAT_EQ(out[b][0][a].item<float>(), expected);
    }
  }
}

TEST(PlanComponents, TopKKeepsLargestAndRenormalises) {
  auto w = torch::tensor({0.1f, 0.4f, 0.2f, 0.3f, 0.5f, 0.1f, 0.3f, 0.1f}).view({2, 4});
  auto plan = plan_components(w, 2, {}, true);
  // Sample 0 keeps {1, 3}, sample 1 keeps {0, 2}: the union is evaluated.
  EXPECT_EQ(plan.components, (std::vector<int64_t>{0, 1, 2, 3}));
  EXPECT_NEAR(plan.weights[0][1].item<float>(), 0.4 / 0.7, 1e-6);
  EXPECT_NEAR(plan.weights[0][3].item<float>(), 0.3 / 0.7, 1e-6);
  EXPECT_EQ(plan.weights[0][0].item<float>(), 0.0f);
  EXPECT_NEAR(plan.weights[1][0].item<float>(), 0.5 / 0.8, 1e-6);
  EXPECT_NEAR(plan.weights[1][2].item<float>(), 0.3 / 0.8, 1e-6);

  auto single = plan_components(w.narrow(0, 0, 1), 2, {}, true);
  EXPECT_EQ(single.components, (std::vector<int64_t>{1, 3}));
  EXPECT_NEAR(single.weights.sum().item<float>(), 1.0, 1e-6);
}

TEST(PlanComponents, MaskExcludesAndRenormalises) {
  auto w = torch::tensor({0.1f, 0.4f, 0.2f, 0.3f}).view({1, 4});
  auto plan = plan_components(w, 0, {1}, true);
  EXPECT_EQ(plan.components, (std::vector<int64_t>{0, 2, 3}));
  EXPECT_NEAR(plan.weights[0][0].item<float>(), 0.1 / 0.6, 1e-6);
  // Top-k ranks only unmasked components.
  auto top = plan_components(w, 1, {1}, true);
  EXPECT_EQ(top.components, (std::vector<int64_t>{3}));
  EXPECT_FLOAT_EQ(top.weights[0][0].item<float>(), 1.0f);
  // Raw mode keeps the weights as they are.
  auto raw = plan_components(w, 2, {}, false);
  EXPECT_FLOAT_EQ(raw.weights[0][0].item<float>(), 0.4f);
  EXPECT_THROW(plan_components(w, 0, {0, 1, 2, 3}, true), std::exception);
  EXPECT_THROW(plan_components(w, 0, {7}, true), std::exception);
}

// Counts evaluations per component and returns eps_i = (i + 1) * x.
class CountingScore : public ScoreFunction {
 public:
  torch::Tensor operator()(const torch::Tensor& x, int64_t, const torch::Tensor&,
                           const std::vector<int64_t>& components) override {
    std::vector<torch::Tensor> out;
    for (auto c : components) {
      ++calls[c];
      out.push_back(x * double(c + 1));
    }
    return torch::stack(out);
  }
  std::map<int64_t, int> calls;
};

TEST(Sampler, MaskedComponentIsNeverEvaluated) {
  NoiseSchedule schedule{pb::SchedulerConfig()};
  CountingScore score;
  auto w = torch::full({3, 4}, 0.25f);
  auto plan = plan_components(w, 0, {2}, true);
  SeededNoise noise({1}, {3});
  sample(schedule, SamplerKind::kDdim, 10, score, torch::zeros({3, 1}), plan, noise, 4, 2);
  EXPECT_EQ(score.calls.count(2), 0u);
  EXPECT_EQ(score.calls[0], 10);
  EXPECT_EQ(score.calls[1], 10);
  EXPECT_EQ(score.calls[3], 10);
}

TEST(Sampler, ComposedScoreDrivesEachStep) {
  // With eps_i = (i + 1) x and weights w, one DDIM step must equal the step on sum w_i eps_i.
  NoiseSchedule schedule{pb::SchedulerConfig()};
  CountingScore score;
  auto w = torch::tensor({0.7f, 0.3f}).view({1, 2});
  auto plan = plan_components(w, 0, {}, true);
  SeededNoise a({5}, {1}), b({5}, {1});
  auto out = sample(schedule, SamplerKind::kDdim, 1, score, torch::zeros({1, 1}), plan, a, 4, 2);
  auto x = b.draw(4, 2);
  auto expected = schedule.ddim_step(x, x * (0.7 * 1 + 0.3 * 2), 0, -100);
  EXPECT_TRUE(torch::allclose(out, expected));
}

TEST(SeededNoise, BatchingDoesNotChangeARequestsNoise) {
  SeededNoise alone({42}, {2});
  SeededNoise batched({7, 42}, {3, 2});
  auto a = alone.draw(4, 2);
  auto b = batched.draw(4, 2);
  EXPECT_TRUE(torch::equal(a, b.narrow(0, 3, 2)));
}

TEST(PolicyAct, TopKEvaluatesOnlyKComponentsAndIsDeterministic) {
  auto policy = Policy::from_config(toy::config(4, 32));
  auto obs = toy::observation(0.3, 1, policy.config());
  auto r1 = policy.act(obs, 11, {});
  auto r2 = policy.act(obs, 11, {});
  EXPECT_TRUE(torch::equal(r1.actions, r2.actions));
  EXPECT_EQ(r1.components.size(), 4u);
  EXPECT_EQ(r1.executed.size(1), policy.config().n_action_steps());
  auto top2 = policy.act(obs, 11, {.top_k = 2});
  EXPECT_EQ(top2.components.size(), 2u);
  EXPECT_NEAR(top2.weights.sum().item<float>(), 1.0, 1e-5);
  EXPECT_EQ((top2.weights > 0).sum().item<int64_t>(), 2);
  auto masked = policy.act(obs, 11, {.mask = {0, 3}});
  EXPECT_EQ(masked.components, (std::vector<int64_t>{1, 2}));
  EXPECT_EQ(masked.weights[0][0].item<float>(), 0.0f);
}

TEST(PolicyAct, WrongObservationShapeNamesTheDimensions) {
  auto policy = Policy::from_config(toy::config(2, 16));
  Observation obs;
  obs.low_dim = torch::zeros({1, 1, 3});
  try {
    policy.act(obs, 0);
    FAIL() << "no error";
  } catch (const std::exception& e) {
    EXPECT_NE(std::string(e.what()).find("[1, 1, 3]"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace fdp::policy
