// Noise schedules against closed-form values computed independently here.
#include <gtest/gtest.h>

#include <cmath>

#include "policy/diffusion/noise_schedule.h"

namespace fdp::policy {
namespace {

pb::SchedulerConfig defaults() { return pb::SchedulerConfig(); }

// squaredcos_cap_v2 written from the formula: abar(t) = cos^2(((t / T) + s) / (1 + s) * pi / 2).
double abar_cos(double i, double n) {
  const double s = 0.008;
  const double v = std::cos((i / n + s) / (1 + s) * M_PI / 2);
  return v * v;
}

TEST(NoiseSchedule, CosineBetasMatchClosedForm) {
  NoiseSchedule s(defaults());
  ASSERT_EQ(s.train_steps(), 100);
  for (int i = 0; i < 100; ++i) {
    const double expected = std::min(1 - abar_cos(i + 1, 100) / abar_cos(i, 100), 0.999);
    EXPECT_NEAR(s.betas()[i], expected, 1e-15) << "beta " << i;
  }
  // The cumulative product telescopes: abar_t = abar(t+1)/abar(0) while no beta is capped.
  for (int i = 0; i < 99; ++i) {
    EXPECT_NEAR(s.alphas_cumprod()[i], abar_cos(i + 1, 100) / abar_cos(0, 100), 1e-12) << i;
  }
  EXPECT_DOUBLE_EQ(s.betas()[99], 0.999);  // the cap binds at the last step
}

// Reference values computed outside this code base (Python 3, math module only, diffusers'
// betas_for_alpha_bar: alpha_bar(t) = cos((t + 0.008) / 1.008 * pi / 2) ** 2,
// beta_i = min(1 - alpha_bar((i + 1) / 100) / alpha_bar(i / 100), 0.999), abar = cumprod(1 - b)):
// a wrong offset, exponent, cap or off-by-one in the C++ schedule shows here even when the
// closed form above were retyped with the same mistake.
TEST(NoiseSchedule, CosineScheduleMatchesReferenceValues) {
  NoiseSchedule s(defaults());
  const std::pair<int, double> betas[] = {{0, 0.0006312815983416931},
                                          {1, 0.0011169370373218523},
                                          {10, 0.00553036971493337},
                                          {50, 0.03154633936072582},
                                          {90, 0.18875144486174278},
                                          {98, 0.7499392803846627},
                                          {99, 0.999}};
  for (const auto& [i, want] : betas) EXPECT_NEAR(s.betas()[i], want, 1e-12 * want) << i;
  const std::pair<int, double> abar[] = {
      {0, 0.9993687184016583},      {1, 0.9982524864661346},     {10, 0.9667167048805273},
      {49, 0.49384359044063775},    {50, 0.4782646329454781},    {90, 0.019544376399434123},
      {98, 0.00024285722793500596}, {99, 2.4285722793500615e-07}};
  for (const auto& [i, want] : abar) EXPECT_NEAR(s.alphas_cumprod()[i], want, 1e-10 * want) << i;
}

TEST(NoiseSchedule, LinearBetas) {
  auto c = defaults();
  c.set_beta_schedule("linear");
  NoiseSchedule s(c);
  EXPECT_NEAR(s.betas()[0], 1e-4, 1e-15);
  EXPECT_NEAR(s.betas()[99], 0.02, 1e-15);
  EXPECT_NEAR(s.betas()[50], 1e-4 + (0.02 - 1e-4) * 50 / 99, 1e-15);
}

TEST(NoiseSchedule, LeadingTimesteps) {
  NoiseSchedule s(defaults());
  EXPECT_EQ(s.timesteps(10), (std::vector<int64_t>{90, 80, 70, 60, 50, 40, 30, 20, 10, 0}));
  EXPECT_EQ(s.timesteps(100).front(), 99);
  EXPECT_EQ(s.timesteps(100).back(), 0);
  EXPECT_THROW(s.timesteps(0), std::exception);
  EXPECT_THROW(s.timesteps(101), std::exception);
}

TEST(NoiseSchedule, DdimStepWithKnownNoiseIsExact) {
  NoiseSchedule s(defaults());
  // x0 inside the clip range and x_t built from it: the step must land exactly on the
  // forward-process point at prev_t with the same eps (DDIM, eta = 0).
  auto x0 = torch::tensor({0.3f, -0.7f, 0.1f, 0.9f}).view({1, 2, 2});
  auto eps = torch::tensor({0.5f, -1.2f, 2.0f, 0.1f}).view({1, 2, 2});
  const int64_t t = 50, prev = 40;
  const double a_t = s.alphas_cumprod()[t], a_p = s.alphas_cumprod()[prev];
  auto xt = std::sqrt(a_t) * x0 + std::sqrt(1 - a_t) * eps;
  auto expected = std::sqrt(a_p) * x0 + std::sqrt(1 - a_p) * eps;
  EXPECT_TRUE(torch::allclose(s.ddim_step(xt, eps, t, prev), expected, 1e-5, 1e-6));
  // Final step with set_alpha_to_one returns x0 itself.
  auto x_last = std::sqrt(s.alphas_cumprod()[0]) * x0 + std::sqrt(1 - s.alphas_cumprod()[0]) * eps;
  EXPECT_TRUE(torch::allclose(s.ddim_step(x_last, eps, 0, -10), x0, 1e-5, 1e-6));
}

TEST(NoiseSchedule, DdimClipsPredictedSample) {
  NoiseSchedule s(defaults());
  auto x = torch::full({1, 1, 1}, 5.0f);
  auto eps = torch::zeros({1, 1, 1});
  // pred x0 = 5 / sqrt(abar) is clipped to 1, so x_prev = sqrt(a_prev) * 1.
  auto out = s.ddim_step(x, eps, 90, 80);
  EXPECT_NEAR(out.item<float>(), std::sqrt(s.alphas_cumprod()[80]), 1e-6);
}

TEST(NoiseSchedule, DdpmPosteriorMeanAndVariance) {
  NoiseSchedule s(defaults());
  const int64_t t = 30;
  const double a_t = s.alphas_cumprod()[t], a_p = s.alphas_cumprod()[t - 1];
  const double beta = s.betas()[t];
  auto x0 = torch::tensor({0.2f}).view({1, 1, 1});
  auto eps = torch::tensor({-0.4f}).view({1, 1, 1});
  auto xt = std::sqrt(a_t) * x0 + std::sqrt(1 - a_t) * eps;
  auto z = torch::tensor({1.5f}).view({1, 1, 1});
  // Posterior q(x_{t-1} | x_t, x0) of Ho et al. (2020), eqs. 6-7.
  const double c0 = std::sqrt(a_p) * beta / (1 - a_t);
  const double ct = std::sqrt(1 - beta) * (1 - a_p) / (1 - a_t);
  const double var = (1 - a_p) / (1 - a_t) * beta;
  auto expected = c0 * x0 + ct * xt + std::sqrt(var) * z;
  EXPECT_TRUE(torch::allclose(s.ddpm_step(xt, eps, t, t - 1, z), expected, 1e-5, 1e-6));
}

// The last DDPM step (t = 0, prev_t < 0: abar_prev = 1) is the posterior mean, which there is the
// predicted x0 itself (c0 = 1, ct = 0), and no noise is added, however large the noise sample:
// with z = 1e9 even the 1e-20 variance floor would move the result by 0.1.
TEST(NoiseSchedule, DdpmLastStepIsTheMeanWithoutNoise) {
  NoiseSchedule s(defaults());
  const double a0 = s.alphas_cumprod()[0];
  auto x0 = torch::tensor({0.2f, -0.6f, 0.9f}).view({1, 3, 1});
  auto eps = torch::tensor({-0.4f, 1.3f, 0.7f}).view({1, 3, 1});
  auto xt = std::sqrt(a0) * x0 + std::sqrt(1 - a0) * eps;
  for (float z : {1.5f, -2.0f, 1e9f}) {
    auto out = s.ddpm_step(xt, eps, 0, -1, torch::full({1, 3, 1}, z));
    EXPECT_TRUE(torch::allclose(out, x0, 1e-5, 1e-6))
        << "z " << z << ": got " << out.flatten() << ", expected x0 " << x0.flatten();
  }
}

TEST(NoiseSchedule, AddNoisePerSampleTimesteps) {
  NoiseSchedule s(defaults());
  auto x0 = torch::ones({2, 1, 1});
  auto n = torch::full({2, 1, 1}, 2.0f);
  auto out = s.add_noise(x0, n, torch::tensor({0, 99}, torch::kInt64));
  EXPECT_NEAR(out[0].item<float>(),
              std::sqrt(s.alphas_cumprod()[0]) + 2 * std::sqrt(1 - s.alphas_cumprod()[0]), 1e-5);
  EXPECT_NEAR(out[1].item<float>(),
              std::sqrt(s.alphas_cumprod()[99]) + 2 * std::sqrt(1 - s.alphas_cumprod()[99]), 1e-5);
}

TEST(NoiseSchedule, RejectsUnknownBetaSchedule) {
  auto c = defaults();
  c.set_beta_schedule("sigmoid");
  try {
    NoiseSchedule s(c);
    FAIL() << "no error";
  } catch (const std::exception& e) {
    EXPECT_NE(std::string(e.what()).find("sigmoid"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace fdp::policy
