// The inference kernels against independent computations: GEMMs against a double-precision
// loop, mish and layer norm against LibTorch, and whole components and act() with the kernels
// on against the same with every layer on LibTorch (nn::enable_kernels(false)).
#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <vector>

#include "policy/components/component_stack.h"
#include "policy/config.h"
#include "policy/nn/kernels.h"
#include "policy/nn/stacked_layers.h"
#include "policy/policy.h"

namespace fdp::policy {
namespace {

// Both builds of the kernels this CPU can run, by name.
std::vector<std::pair<std::string, nn::detail::Kernels>> kernel_builds() {
  std::vector<std::pair<std::string, nn::detail::Kernels>> out = {
      {"generic", nn::detail::generic_kernels()}};
  if (__builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma"))
    out.emplace_back("avx2", nn::detail::avx2_kernels());
  return out;
}

// Restores the kernels' switch however a test ends.
struct KernelsOff {
  KernelsOff() { nn::enable_kernels(false); }
  ~KernelsOff() { nn::enable_kernels(true); }
};

TEST(Kernels, GemmsEqualADoublePrecisionLoop) {
  std::mt19937 gen(7);
  std::uniform_real_distribution<float> u(-1.f, 1.f);
  for (const auto& [name, k] : kernel_builds()) {
    for (int64_t rows : {1, 2, 3, 4, 5, 8, 9}) {
      for (int64_t len : {1, 7, 64}) {
        for (int64_t out : {1, 8, 15, 16, 17, 33, 130}) {
          std::vector<float> x(rows * len), w(len * out), b(out);
          for (auto* v : {&x, &w, &b})
            for (auto& e : *v) e = u(gen);
          const auto packed = nn::pack(w.data(), len, out);
          for (bool bias : {false, true}) {
            // The packed product is also checked accumulating onto a y that holds 0.5.
            std::vector<float> plain(rows * out, NAN), pk(rows * out, NAN), acc(rows * out, 0.5f);
            k.small_gemm(x.data(), rows, w.data(), bias ? b.data() : nullptr, plain.data(), len,
                         out);
            k.packed_gemm(x.data(), rows, packed.panels.data(), len, out, bias ? b.data() : nullptr,
                          pk.data(), false);
            k.packed_gemm(x.data(), rows, packed.panels.data(), len, out, bias ? b.data() : nullptr,
                          acc.data(), true);
            for (int64_t r = 0; r < rows; ++r) {
              for (int64_t o = 0; o < out; ++o) {
                double ref = bias ? b[o] : 0.0;
                for (int64_t i = 0; i < len; ++i) ref += double(x[r * len + i]) * w[i * out + o];
                const auto where = name + " rows " + std::to_string(rows) + " len " +
                                   std::to_string(len) + " out " + std::to_string(out) + " bias " +
                                   std::to_string(bias) + " at " + std::to_string(r) + "," +
                                   std::to_string(o);
                const double tol = 1e-5 * (1 + std::abs(ref));
                ASSERT_NEAR(plain[r * out + o], ref, tol) << where;
                ASSERT_NEAR(pk[r * out + o], ref, tol) << where;
                ASSERT_NEAR(acc[r * out + o], ref + 0.5, tol) << where;
              }
            }
          }
        }
      }
    }
  }
}

TEST(Kernels, MishEqualsLibTorchAcrossItsRange) {
  // Both sides of the exponential's clamps (-88, 88) and of softplus' threshold (20), every
  // length tail (n % 8 != 0).
  auto x =
      torch::cat({torch::linspace(-120, 120, 24001),
                  torch::tensor({-88.5f, -88.f, -87.9f, 19.99f, 20.f, 20.01f, 0.f, -0.f, 1e-8f})});
  const auto expected = nn::mish(x);
  for (const auto& [name, k] : kernel_builds()) {
    for (int64_t n : {x.numel(), int64_t{5}, int64_t{13}}) {
      auto y = torch::full({n}, NAN);
      k.mish(x.data_ptr<float>(), y.data_ptr<float>(), n);
      auto want = expected.narrow(0, 0, n);
      const float err = ((y - want).abs() / (want.abs() + 1e-6)).max().item<float>();
      EXPECT_LT(err, 2e-6) << name << " n " << n;
    }
  }
}

TEST(Kernels, LayerNormEqualsLibTorch) {
  torch::manual_seed(3);
  for (int64_t n : {1, 7, 128}) {
    auto x = torch::randn({n}) * 5 + 3;
    auto g = torch::randn({n}), b = torch::randn({n});
    auto y = torch::empty({n});
    nn::layer_norm(x.data_ptr<float>(), g.data_ptr<float>(), b.data_ptr<float>(),
                   y.data_ptr<float>(), n);
    EXPECT_TRUE(torch::allclose(y, torch::layer_norm(x, {n}) * g + b, 1e-5, 1e-5)) << n;
  }
}

pb::ComponentConfig mlp_component(int width) {
  pb::ComponentConfig c;
  c.mutable_mlp()->set_width(width);
  c.mutable_mlp()->set_depth(2);
  c.mutable_mlp()->set_step_embed_dim(16);
  return c;
}

pb::ComponentConfig unet_component(int64_t kernel) {
  pb::ComponentConfig c;
  auto* u = c.mutable_unet1d();
  for (int d : {16, 32, 64}) u->add_down_dims(d);
  u->set_step_embed_dim(16);
  u->set_kernel_size(kernel);
  u->set_n_groups(8);
  return c;
}

// A stack's prepared inference with the kernels on equals the same with LibTorch, for every
// batch size the kernels take, before and after its weights change in place.
void expect_kernels_equal_torch(const pb::ComponentConfig& config, int64_t k) {
  const ComponentShape shape{16, 3, 10};
  auto stack = make_component_stack(config, shape, k);
  torch::NoGradGuard ng;
  auto check = [&](int64_t b, int64_t timestep) {
    auto x = torch::randn({b, shape.horizon, shape.action_dim});
    auto cond = torch::randn({b, shape.cond_dim});
    auto cache = stack->prepare(cond);
    auto fast = stack->forward_prepared(x, timestep, cond, cache.get());
    KernelsOff off;
    auto c2 = stack->prepare(cond);
    auto slow = stack->forward_prepared(x, timestep, cond, c2.get());
    EXPECT_TRUE(torch::allclose(fast, slow, 1e-5, 1e-5))
        << architecture_name(config) << " K " << k << " batch " << b << ": max diff "
        << (fast - slow).abs().max().item<float>();
  };
  for (int64_t b : {1, 2, 3, 5, 8}) check(b, 37);
  // A subset of rows, out of order (top-k, masks): evaluated in place, equal to those rows of
  // the whole stack's LibTorch evaluation.
  if (k > 1) {
    const std::vector<int64_t> rows = {k - 1, 0};
    for (int64_t b : {1, 4}) {
      auto x = torch::randn({b, shape.horizon, shape.action_dim});
      auto cond = torch::randn({b, shape.cond_dim});
      auto cache = stack->prepare_rows(cond, rows);
      auto fast = stack->forward_prepared(x, 12, cond, cache.get());
      KernelsOff off;
      auto all = stack->prepare(cond);
      auto slow = stack->forward_prepared(x, 12, cond, all.get())
                      .index_select(0, torch::tensor(rows, torch::kInt64));
      EXPECT_TRUE(torch::allclose(fast, slow, 1e-5, 1e-5))
          << architecture_name(config) << " rows {" << rows[0] << "," << rows[1] << "} batch " << b;
      auto slow_rows = stack->prepare_rows(cond, rows);
      EXPECT_TRUE(
          torch::allclose(stack->forward_prepared(x, 12, cond, slow_rows.get()), slow, 1e-5, 1e-5));
    }
  }
  // Weights changed in place (training, streaming): the packed copies must be rebuilt.
  for (auto& p : stack->parameters()) p.mul_(0.9);
  check(2, 37);
}

TEST(Kernels, MlpComponentsEqualLibTorch) {
  torch::manual_seed(11);
  for (int width : {32, 40}) {
    for (int64_t k : {1, 3}) expect_kernels_equal_torch(mlp_component(width), k);
  }
}

TEST(Kernels, Unet1dComponentsEqualLibTorch) {
  torch::manual_seed(12);
  for (int64_t kernel : {3, 5}) {
    for (int64_t k : {1, 2}) expect_kernels_equal_torch(unet_component(kernel), k);
  }
}

// A router's batch holds requests at different denoising steps: each row of a prepared
// evaluation with its own timestep equals that row evaluated alone by the training path
// (LibTorch, one timestep per row), with the kernels and without, for all K and for a subset.
void expect_rows_at_their_own_timesteps(const pb::ComponentConfig& config, int64_t k) {
  const ComponentShape shape{16, 3, 10};
  auto stack = make_component_stack(config, shape, k);
  torch::NoGradGuard ng;
  const std::vector<int64_t> ts = {99, 37, 37, 0};
  const int64_t b = static_cast<int64_t>(ts.size());
  auto x = torch::randn({b, shape.horizon, shape.action_dim});
  auto cond = torch::randn({b, shape.cond_dim});
  std::vector<torch::Tensor> alone;
  for (int64_t r = 0; r < b; ++r) {
    alone.push_back(stack->forward(x.narrow(0, r, 1), torch::tensor({ts[r]}, torch::kInt64),
                                   cond.narrow(0, r, 1)));
  }
  const auto want = torch::cat(alone, 1);  // [K, B, H, A]
  auto check = [&](const torch::Tensor& got, const std::string& what) {
    ASSERT_EQ(got.sizes(), want.sizes()) << what;
    EXPECT_TRUE(torch::allclose(got, want, 1e-5, 1e-5))
        << architecture_name(config) << " K " << k << " " << what << ": max diff "
        << (got - want).abs().max().item<float>();
  };
  auto cache = stack->prepare(cond);
  check(stack->forward_prepared_rows(x, ts, cond, cache.get()), "kernels");
  {
    KernelsOff off;
    auto c2 = stack->prepare(cond);
    check(stack->forward_prepared_rows(x, ts, cond, c2.get()), "LibTorch");
  }
  if (k > 1) {
    const std::vector<int64_t> rows = {k - 1, 0};
    auto subset = stack->prepare_rows(cond, rows);
    auto got = stack->forward_prepared_rows(x, ts, cond, subset.get());
    auto w = want.index_select(0, torch::tensor(rows, torch::kInt64));
    EXPECT_TRUE(torch::allclose(got, w, 1e-5, 1e-5))
        << architecture_name(config) << " rows {" << rows[0] << "," << rows[1] << "}";
  }
}

TEST(Kernels, PreparedRowsAtTheirOwnTimestepsEqualEachRowAlone) {
  torch::manual_seed(13);
  for (int64_t k : {1, 3}) {
    expect_rows_at_their_own_timesteps(mlp_component(32), k);
    expect_rows_at_their_own_timesteps(unet_component(3), k);
  }
}

TEST(Kernels, ActEqualsLibTorchForEveryPlanAndSampler) {
  auto config = default_low_dim_config(9, 3, 4);
  for (auto& c : *config.mutable_components()) c.mutable_mlp()->set_width(48);
  auto policy = Policy::from_config(config);
  for (int64_t batch : {1, 3}) {
    Observation obs;
    obs.low_dim = torch::randn({batch, config.n_obs_steps(), 9});
    for (const ActOptions& opt :
         {ActOptions{}, ActOptions{.top_k = 2}, ActOptions{.mask = {1}},
          ActOptions{.top_k = 1, .mask = {0, 2}}, ActOptions{.steps = 100, .ddpm = true}}) {
      auto fast = policy.act(obs, 5, opt).actions;
      torch::Tensor slow;
      {
        KernelsOff off;
        slow = policy.act(obs, 5, opt).actions;
      }
      EXPECT_TRUE(torch::allclose(fast, slow, 1e-5, 1e-5))
          << "batch " << batch << " top_k " << opt.top_k << " ddpm " << opt.ddpm << ": max diff "
          << (fast - slow).abs().max().item<float>();
    }
  }
}

}  // namespace
}  // namespace fdp::policy
