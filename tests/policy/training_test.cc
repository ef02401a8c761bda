// Training steps, freezing and adaptation: what moves and what stays bitwise equal.
#include <gtest/gtest.h>

#include <ATen/CPUGeneratorImpl.h>

#include "policy/model.h"
#include "policy/policy.h"
#include "policy/toy_task.h"
#include "policy/train/optimizer.h"

namespace fdp::policy {
namespace {

using Snapshot = std::map<std::string, torch::Tensor>;

Snapshot snapshot(PolicyModel& m) {
  Snapshot s;
  for (const auto& module : m.module_names()) {
    for (const auto& [name, t] : m.module_parameters(module))
      s[module + "/" + name] = t.detach().clone();
  }
  return s;
}

// Two snapshots to compare tensor by tensor: non-empty (a loop over an empty one checks
// nothing), every module of `m` present, and the same tensor names in both.
::testing::AssertionResult comparable(const Snapshot& a, const Snapshot& b, PolicyModel& m) {
  if (a.empty()) return ::testing::AssertionFailure() << "empty snapshot";
  for (const auto& module : m.module_names()) {
    const auto it = a.lower_bound(module + "/");
    if (it == a.end() || it->first.rfind(module + "/", 0) != 0)
      return ::testing::AssertionFailure() << "no tensor of module " << module;
  }
  if (a.size() != b.size())
    return ::testing::AssertionFailure() << a.size() << " vs " << b.size() << " tensors";
  for (const auto& [name, t] : a) {
    if (!b.count(name)) return ::testing::AssertionFailure() << name << " missing";
  }
  return ::testing::AssertionSuccess();
}

pb::PolicyConfig small_config(int64_t k) {
  auto c = toy::config(k, 32);
  c.mutable_encoder()->mutable_low_dim()->add_hidden(8);  // give the encoder parameters
  c.mutable_train()->mutable_optimizer()->set_warmup_steps(0);
  c.mutable_train()->mutable_optimizer()->set_weight_decay(0.1);  // would move frozen ones
  return c;
}

class Training : public ::testing::Test {
 protected:
  Policy train(Policy policy, int steps) {
    for (int i = 0; i < steps; ++i) policy.train_step(toy::sample_batch(policy.config(), 32, gen_));
    return policy;
  }
  torch::Generator gen_ = at::make_generator<at::CPUGeneratorImpl>(9);
};

TEST_F(Training, OneStepMovesEveryTrainableTensor) {
  auto policy = Policy::from_config(small_config(4));
  auto before = snapshot(policy.trained_model());
  policy = train(std::move(policy), 1);
  auto after = snapshot(policy.trained_model());
  ASSERT_TRUE(comparable(before, after, policy.trained_model()));
  for (const auto& [name, t] : before) {
    // Every tensor of every component, the router and the encoder changes. (Router input is
    // detached, so the encoder learns only through the components.)
    EXPECT_FALSE(torch::equal(t, after.at(name))) << name << " did not move";
  }
}

TEST_F(Training, FrozenComponentIsBitwiseUnchangedAfter50Steps) {
  auto policy = Policy::from_config(small_config(3));
  policy.set_component_frozen(1, true);
  auto live0 = snapshot(policy.trained_model());
  auto ema0 = snapshot(policy.inference_model());
  policy = train(std::move(policy), 50);
  auto live = snapshot(policy.trained_model());
  auto ema = snapshot(policy.inference_model());
  ASSERT_TRUE(comparable(live0, live, policy.trained_model()));
  ASSERT_TRUE(comparable(ema0, ema, policy.inference_model()));
  for (const auto& [name, t] : live0) {
    if (name.rfind("component.1/", 0) == 0) {
      EXPECT_TRUE(torch::equal(t, live.at(name))) << name << " moved while frozen";
      EXPECT_TRUE(torch::equal(ema0.at(name), ema.at(name)))
          << "EMA of " << name << " moved while frozen";
    } else {
      EXPECT_FALSE(torch::equal(t, live.at(name))) << name;
    }
  }
}

TEST_F(Training, AdaptationModesTrainExactlyTheirParameters) {
  auto base = train(Policy::from_config(small_config(4)), 2);
  base.save(testing::TempDir() + "/adapt_base.pb");
  struct Case {
    AdaptMode mode;
    std::vector<std::string> moving;  // module prefixes that must move
  };
  const std::vector<Case> cases = {
      {AdaptMode::kRouter, {"router/"}},
      {AdaptMode::kRouterEncoder, {"router/", "encoder/"}},
      {AdaptMode::kNewComponent, {"router/", "component.4/"}},
      {AdaptMode::kNewComponentEncoder, {"router/", "encoder/", "component.4/"}},
      {AdaptMode::kFull, {"router/", "encoder/", "component."}},
  };
  std::map<AdaptMode, double> fractions;
  for (const auto& c : cases) {
    auto policy = Policy::load(testing::TempDir() + "/adapt_base.pb");
    auto report = policy.adapt(c.mode);
    fractions[c.mode] = report.fraction();
    auto before = snapshot(policy.trained_model());
    policy = train(std::move(policy), 20);
    auto after = snapshot(policy.trained_model());
    ASSERT_TRUE(comparable(before, after, policy.trained_model())) << adapt_mode_name(c.mode);
    int64_t moved = 0;
    for (const auto& [name, t] : before) {
      bool should = false;
      for (const auto& p : c.moving) should |= name.rfind(p, 0) == 0;
      if (should) {
        EXPECT_FALSE(torch::equal(t, after.at(name))) << adapt_mode_name(c.mode) << ": " << name;
        moved += t.numel();
      } else {
        EXPECT_TRUE(torch::equal(t, after.at(name)))
            << adapt_mode_name(c.mode) << ": " << name << " moved";
      }
    }
    EXPECT_EQ(moved, report.trainable) << adapt_mode_name(c.mode);
  }
  // The paper's ordering: router < router+encoder, new-component < full = 1.
  EXPECT_LT(fractions[AdaptMode::kRouter], fractions[AdaptMode::kRouterEncoder]);
  EXPECT_LT(fractions[AdaptMode::kNewComponent], 0.5);
  EXPECT_GT(fractions[AdaptMode::kNewComponent], fractions[AdaptMode::kRouterEncoder]);
  EXPECT_GT(fractions[AdaptMode::kNewComponentEncoder], fractions[AdaptMode::kNewComponent]);
  EXPECT_LT(fractions[AdaptMode::kNewComponentEncoder], 0.5);
  EXPECT_DOUBLE_EQ(fractions[AdaptMode::kFull], 1.0);
}

TEST_F(Training, UpcycledComponentIsTheMeanWithinTheNoiseBound) {
  auto policy = train(Policy::from_config(small_config(3)), 3);
  std::vector<std::vector<std::pair<std::string, torch::Tensor>>> old;
  for (int i = 0; i < 3; ++i)
    old.push_back(policy.trained_model().module_parameters(component_module(i)));
  auto router_w = policy.trained_model().router()->fc2->weight.detach().clone();
  policy.adapt(AdaptMode::kNewComponent, {.noise = 0.01});
  ASSERT_EQ(policy.num_components(), 4);
  auto fresh = policy.trained_model().module_parameters(component_module(3));
  for (size_t t = 0; t < fresh.size(); ++t) {
    auto mean = (old[0][t].second + old[1][t].second + old[2][t].second) / 3;
    auto diff = fresh[t].second - mean;
    EXPECT_GE(diff.min().item<float>(), -1e-6) << fresh[t].first;
    EXPECT_LT(diff.max().item<float>(), 0.01 + 1e-6) << fresh[t].first;
  }
  // Old components are copied exactly; the router grew one row (mean + noise), bias zero.
  for (int i = 0; i < 3; ++i) {
    auto now = policy.trained_model().module_parameters(component_module(i));
    for (size_t t = 0; t < now.size(); ++t)
      EXPECT_TRUE(torch::equal(now[t].second, old[i][t].second));
  }
  auto& r = policy.trained_model().router();
  EXPECT_TRUE(torch::equal(r->fc2->weight.narrow(0, 0, 3), router_w));
  auto new_row = r->fc2->weight[3] - router_w.mean(0);
  EXPECT_GE(new_row.min().item<float>(), -1e-6);
  EXPECT_LT(new_row.max().item<float>(), 0.01 + 1e-6);
  EXPECT_EQ(r->fc2->bias[3].item<float>(), 0.0f);
  EXPECT_TRUE(policy.component_frozen(0));
  EXPECT_FALSE(policy.component_frozen(3));
}

// Eight new-component stages in a row (4 -> 12): at every stage exactly the router and the new
// component train, and every earlier component keeps, bit for bit, the trained and EMA weights
// it had when its own stage ended.
TEST_F(Training, ContinualAdaptationGrowsToTwelveComponents) {
  auto policy = train(Policy::from_config(small_config(4)), 2);
  Snapshot done_live, done_ema;  // components whose stage has ended, as they ended it
  auto record = [&](int64_t c) {
    const auto module = component_module(c);
    for (const auto& [name, t] : policy.trained_model().module_parameters(module))
      done_live[module + "/" + name] = t.detach().clone();
    for (const auto& [name, t] : policy.inference_model().module_parameters(module))
      done_ema[module + "/" + name] = t.detach().clone();
  };
  auto expect_done_unchanged = [&](const std::string& when) {
    const auto live = snapshot(policy.trained_model()), ema = snapshot(policy.inference_model());
    ASSERT_FALSE(done_live.empty());
    ASSERT_EQ(done_live.size(), done_ema.size());
    for (const auto& [name, t] : done_live) {
      ASSERT_TRUE(live.count(name)) << name;
      EXPECT_TRUE(torch::equal(t, live.at(name))) << name << " moved " << when;
      EXPECT_TRUE(torch::equal(done_ema.at(name), ema.at(name)))
          << "EMA of " << name << " moved " << when;
    }
  };
  for (int64_t c = 0; c < 4; ++c) record(c);
  for (int64_t k = 4; k < 12; ++k) {
    SCOPED_TRACE("stage adding component " + std::to_string(k));
    const auto report = policy.adapt(AdaptMode::kNewComponent, {.source = 0, .seed = uint64_t(k)});
    ASSERT_EQ(policy.num_components(), k + 1);
    expect_done_unchanged("by the adaptation");
    // The trainable set is exactly the router and the new component.
    const std::string fresh = component_module(k) + "/";
    auto trains = [&](const std::string& name) {
      return name.rfind("router/", 0) == 0 || name.rfind(fresh, 0) == 0;
    };
    auto before = snapshot(policy.trained_model());
    int64_t expected_trainable = 0;
    for (const auto& [name, t] : before) expected_trainable += trains(name) ? t.numel() : 0;
    EXPECT_EQ(report.trainable, expected_trainable);
    for (int64_t c = 0; c <= k; ++c) EXPECT_EQ(policy.component_frozen(c), c < k) << c;
    policy = train(std::move(policy), 2);
    const auto after = snapshot(policy.trained_model());
    ASSERT_TRUE(comparable(before, after, policy.trained_model()));
    for (const auto& [name, t] : before) {
      if (trains(name)) {
        EXPECT_FALSE(torch::equal(t, after.at(name))) << name << " did not train";
      } else {
        EXPECT_TRUE(torch::equal(t, after.at(name))) << name << " moved while frozen";
      }
    }
    expect_done_unchanged("by training");
    record(k);
  }
  EXPECT_EQ(policy.num_components(), 12);
  auto r = policy.act(toy::observation(0.5, 4, policy.config()), 3);
  EXPECT_EQ(r.weights.size(1), 12);
  EXPECT_TRUE(torch::isfinite(r.actions).all().item<bool>());
}

// The training loss is the composed one, MSE(eps, sum_i w_i eps_i), computed here by hand from
// the same draws (noise, then timesteps) eval_loss makes from its seed. A per-component loss
// sum_i w_i MSE(eps, eps_i) is larger (Jensen) by the weighted spread of the components, far
// beyond the tolerance.
TEST_F(Training, EvalLossIsTheComposedNoiseMse) {
  auto policy = train(Policy::from_config(small_config(3)), 5);
  auto gen = at::make_generator<at::CPUGeneratorImpl>(4);
  const auto batch = toy::sample_batch(policy.config(), 16, gen);
  const uint64_t seed = 21;
  const double got = policy.eval_loss(batch, seed);

  torch::NoGradGuard no_grad;
  auto& m = policy.inference_model();
  m.train(false);
  auto g = at::make_generator<at::CPUGeneratorImpl>(seed);
  const auto cond = m.encode(batch.obs);
  const auto w = m.router()->forward(cond).to(torch::kDouble);  // [B, K]
  const auto a0 = m.normaliser().action.normalise(batch.actions);
  const auto noise = torch::randn(a0.sizes(), g, torch::kFloat32);
  const int64_t b = a0.size(0), k = w.size(1);
  const auto t = torch::randint(policy.schedule().train_steps(), {b}, g, torch::kInt64);
  // Forward process per sample from the schedule's alphas_cumprod.
  std::vector<torch::Tensor> rows;
  for (int64_t i = 0; i < b; ++i) {
    const double abar = policy.schedule().alphas_cumprod().at(t[i].item<int64_t>());
    rows.push_back(std::sqrt(abar) * a0[i] + std::sqrt(1 - abar) * noise[i]);
  }
  const auto noisy = torch::stack(rows);
  const auto eps = m.eval_components(noisy, t, cond).to(torch::kDouble);  // [K, B, H, A]
  ASSERT_EQ(eps.size(0), k);
  const auto n = noise.to(torch::kDouble);
  double composed = 0, per_component = 0;
  for (int64_t i = 0; i < b; ++i) {
    auto mix = torch::zeros_like(n[i]);
    for (int64_t c = 0; c < k; ++c) {
      const double wc = w[i][c].item<double>();
      mix += wc * eps[c][i];
      per_component += wc * (eps[c][i] - n[i]).pow(2).sum().item<double>();
    }
    composed += (mix - n[i]).pow(2).sum().item<double>();
  }
  composed /= double(n.numel());
  per_component /= double(n.numel());
  EXPECT_NEAR(got, composed, 1e-5 * composed);
  EXPECT_GT(per_component - composed, 100 * 1e-5 * composed)
      << "the check above would not tell the composed loss from the per-component one";
}

TEST(RoutingInformation, ClosedForms) {
  auto info = [](std::vector<float> w, int64_t k) {
    return routing_information(torch::tensor(w).view({-1, k})).item<double>();
  };
  EXPECT_NEAR(info({0.25f, 0.25f, 0.25f, 0.25f, 0.25f, 0.25f, 0.25f, 0.25f}, 4), 0.0, 1e-7);
  // One-hot, every component used once: ln K. All on one component: 0.
  EXPECT_NEAR(info({1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1}, 4), std::log(4.0), 1e-6);
  EXPECT_NEAR(info({0, 1, 0, 1, 0, 1}, 2), 0.0, 1e-6);
  // (3/4, 1/4) and (1/4, 3/4): ln 2 - H(3/4, 1/4).
  const double h = -(0.75 * std::log(0.75) + 0.25 * std::log(0.25));
  EXPECT_NEAR(info({0.75f, 0.25f, 0.25f, 0.75f}, 2), std::log(2.0) - h, 1e-6);
  // Exact zeros keep the gradient finite.
  auto w = torch::tensor({1.0f, 0.0f, 0.0f, 1.0f}).view({2, 2}).requires_grad_();
  routing_information(w).backward();
  EXPECT_TRUE(torch::isfinite(w.grad()).all().item<bool>());
}

// The specialisation term does what it is for: trained with it, the router sends different
// observations to different components; trained without, on the same batches, it does not.
TEST_F(Training, RouterSpecialisationSpreadsObservationsOverComponents) {
  auto information_after = [&](double weight) {
    auto config = small_config(3);
    config.mutable_train()->set_router_specialisation(weight);
    config.mutable_train()->mutable_optimizer()->set_lr(1e-3);
    config.mutable_train()->mutable_optimizer()->set_weight_decay(1e-6);
    torch::manual_seed(1);  // initialisation draws from the global generator
    auto policy = Policy::from_config(config);
    gen_ = at::make_generator<at::CPUGeneratorImpl>(9);
    policy = train(std::move(policy), 300);
    auto gen = at::make_generator<at::CPUGeneratorImpl>(4);
    const auto batch = toy::sample_batch(policy.config(), 256, gen);
    torch::NoGradGuard no_grad;
    auto& m = policy.inference_model();
    return routing_information(m.router()->forward(m.encode(batch.obs))).item<double>();
  };
  // Uniform weights are a saddle of the term: it grows from the small differences between
  // samples at initialisation, faster the larger λ (after 300 steps here: λ = 0.5 reached
  // 0.32, 1 reached 0.51, 3 reached 0.53 of at most ln 3 = 1.10).
  const double without = information_after(0.0), with = information_after(3.0);
  EXPECT_LT(without, 0.05);
  EXPECT_GT(with, 0.4) << "without: " << without;
}

// The router service's side of new-component adaptation: it installs the learner's grown
// router, or, when the streamed router does not fit, changes nothing.
TEST_F(Training, GrowServedInstallsTheStreamedRouterOrNothing) {
  auto serving = Policy::from_config(small_config(3));
  auto learner = Policy::from_config(small_config(3));
  learner.adapt(AdaptMode::kNewComponent, {.source = 1});
  learner = train(std::move(learner), 3);
  auto twice = Policy::from_config(small_config(3));
  twice.adapt(AdaptMode::kNewComponent);
  twice.adapt(AdaptMode::kNewComponent);
  const auto cond = torch::randn({5, serving.inference_model().shape().cond_dim}, gen_);
  torch::NoGradGuard no_grad;
  const auto before = serving.inference_model().router()->forward(cond);

  // Five outputs for one added component: rejected, nothing changed.
  EXPECT_THROW(serving.grow_served({1}, twice.inference_module("router").tensors, "test"),
               std::exception);
  EXPECT_EQ(serving.num_components(), 3);
  EXPECT_TRUE(torch::equal(serving.inference_model().router()->forward(cond), before));

  serving.grow_served({1}, learner.inference_module("router").tensors, "test");
  EXPECT_EQ(serving.num_components(), 4);
  EXPECT_EQ(serving.config().components(3).DebugString(),
            learner.config().components(3).DebugString());
  EXPECT_TRUE(torch::equal(serving.inference_model().router()->forward(cond),
                           learner.inference_model().router()->forward(cond)));
}

// A checkpoint holds what training needs to go on exactly: raw weights, EMA, AdamW moments
// and the noise generator. Saving and loading mid-run changes nothing, bit for bit.
TEST_F(Training, SaveAndLoadMidRunContinuesBitwise) {
  auto config = small_config(3);
  config.mutable_train()->set_seed(5);  // both runs start from the same weights
  auto straight = train(Policy::from_config(config), 6);
  gen_ = at::make_generator<at::CPUGeneratorImpl>(9);
  auto first = train(Policy::from_config(config), 3);
  const std::string path = ::testing::TempDir() + "/fdp_resume_bitwise.pb";
  first.save(path);
  auto resumed = train(Policy::load(path), 3);
  EXPECT_EQ(resumed.step(), 6);
  for (bool ema : {false, true}) {
    auto of = [&](Policy& p) -> PolicyModel& {
      return ema ? p.inference_model() : p.trained_model();
    };
    const auto a = snapshot(of(straight)), b = snapshot(of(resumed));
    ASSERT_TRUE(comparable(a, b, of(straight))) << "ema " << ema;
    for (const auto& [name, t] : a) EXPECT_TRUE(torch::equal(t, b.at(name))) << name << ema;
  }
  std::remove(path.c_str());
}

// Freezing and unfreezing rebuilds the optimiser's masks but keeps its moments: a round trip
// between two steps leaves training exactly where it was.
TEST_F(Training, FreezeRoundTripKeepsTheOptimiserState) {
  auto config = small_config(3);
  config.mutable_train()->set_seed(5);
  auto straight = train(Policy::from_config(config), 4);
  gen_ = at::make_generator<at::CPUGeneratorImpl>(9);
  auto toggled = train(Policy::from_config(config), 2);
  toggled.set_component_frozen(1, true);
  toggled.set_component_frozen(1, false);
  toggled = train(std::move(toggled), 2);
  const auto a = snapshot(straight.trained_model()), b = snapshot(toggled.trained_model());
  ASSERT_TRUE(comparable(a, b, straight.trained_model()));
  for (const auto& [name, t] : a) EXPECT_TRUE(torch::equal(t, b.at(name))) << name;
}

TEST(Schedules, WarmupCosineAndEmaDecay) {
  pb::OptimizerConfig o;
  o.set_warmup_steps(10);
  o.set_total_steps(110);
  EXPECT_DOUBLE_EQ(lr_multiplier(o, 0), 0.1);
  EXPECT_DOUBLE_EQ(lr_multiplier(o, 9), 1.0);
  EXPECT_NEAR(lr_multiplier(o, 60), 0.5, 1e-12);
  EXPECT_NEAR(lr_multiplier(o, 110), 0.0, 1e-12);
  pb::EmaConfig e;
  EXPECT_EQ(ema_decay(e, 1), 0.0);
  EXPECT_NEAR(ema_decay(e, 11), 1 - std::pow(11.0, -0.75), 1e-12);
  EXPECT_DOUBLE_EQ(ema_decay(e, 100000000), 0.9999);
}

TEST(TrainBatchChecks, NonFiniteBatchIsRejectedWithoutUpdating) {
  auto policy = Policy::from_config(small_config(2));
  auto gen = at::make_generator<at::CPUGeneratorImpl>(1);
  auto batch = toy::sample_batch(policy.config(), 8, gen);
  batch.actions[3][0][1] = std::numeric_limits<float>::quiet_NaN();
  auto before = snapshot(policy.trained_model());
  EXPECT_THROW(policy.train_step(batch), std::exception);
  auto after = snapshot(policy.trained_model());
  ASSERT_TRUE(comparable(before, after, policy.trained_model()));
  for (const auto& [name, t] : before) EXPECT_TRUE(torch::equal(t, after.at(name))) << name;
  EXPECT_EQ(policy.step(), 0);
}

}  // namespace
}  // namespace fdp::policy
