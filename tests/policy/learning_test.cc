// Learning test: on a synthetic task whose answer is known — 2-D actions from four
// well-separated modes whose mixture depends on a 1-D observation — a trained FDP (K = 4)
// samples every mode in the right proportions. The same measure is reported for DP (K = 1
// with about the same parameter budget).
#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <vector>

#include "common/log.h"
#include "policy/policy.h"
#include "policy/toy_task.h"

namespace fdp::policy {
namespace {

constexpr int kSteps = 1500;
constexpr int kSamples = 1000;
// Total-variation tolerance: sampling noise alone (1000 samples, 4 modes) has a TV of about
// 0.02 on average; 0.12 allows for model error while rejecting a collapsed or wrong mixture
// (a policy that ignores o samples the marginal over o ~ U[0, 1], 0.25 each, which is at TV
// 0.36 from [0.43, 0.43, 0.07, 0.07] at o = 0.1 and from its mirror at o = 0.9; one mode lost
// costs >= 0.07).
// Sampled with DDPM over all 100 training steps: 10-step DDIM flattens the mixture
// noticeably on this task (TV 0.08 vs 0.05 for the same weights; see docs/policy.md).
constexpr double kTolerance = 0.12;
// The DP baseline (K = 1, same budget) is worse at o = 0.1 (TV 0.13 measured, docs/policy.md):
// its bound only rejects a baseline that did not learn the o-dependence (blind: 0.36).
constexpr double kBaselineTolerance = 0.2;

// Every mode is sampled at least half as often as expected. Sampling noise alone goes below that
// with probability < 1e-5 even for the rarest mode (p = 0.07, 1000 samples: sd 0.008, half the
// share is 4.3 sd below it), so a failure is a mode the model (nearly) lost: a mode drawn once
// in 1000 where 70 are expected fails, as does one drawn 30 times.
void expect_every_mode_sampled(const std::vector<double>& empirical,
                               const std::vector<double>& expected, const std::string& where) {
  ASSERT_EQ(empirical.size(), size_t(toy::kModes)) << where;
  ASSERT_EQ(expected.size(), size_t(toy::kModes)) << where;
  for (int j = 0; j < toy::kModes; ++j) {
    const double sd = std::sqrt(expected[j] * (1 - expected[j]) / kSamples);
    EXPECT_GE(empirical[j], expected[j] / 2)
        << "mode " << j << " at " << where << ": share " << empirical[j] << ", expected "
        << expected[j] << " (binomial sd " << sd << ")";
    EXPECT_GE(expected[j] / 2, 4 * sd) << "the bound is within sampling noise";
  }
}

struct Result {
  double tv_lo, tv_hi, seconds;
  std::vector<double> lo, hi, expected_lo, expected_hi;
};

Result train_and_measure(int64_t k, int64_t width) {
  auto config = toy::config(k, width);
  config.mutable_train()->mutable_optimizer()->set_total_steps(kSteps);
  config.mutable_train()->set_seed(17);
  auto policy = Policy::from_config(config);
  const auto start = std::chrono::steady_clock::now();
  toy::train(policy, kSteps, 256, 123);
  Result r;
  r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  const ActOptions ddpm{.steps = 100, .ddpm = true};
  auto lo = toy::evaluate(policy, 0.1, kSamples, 1, ddpm);
  auto hi = toy::evaluate(policy, 0.9, kSamples, 2, ddpm);
  r.tv_lo = lo.total_variation;
  r.tv_hi = hi.total_variation;
  r.lo = lo.empirical;
  r.hi = hi.empirical;
  r.expected_lo = lo.expected;
  r.expected_hi = hi.expected;
  fdp::log::get("test")->warn(
      "K={} width={}: TV(o=0.1)={:.3f} [{:.2f}] TV(o=0.9)={:.3f} [{:.2f}] expected [{:.2f}] / "
      "[{:.2f}], "
      "{} steps in {:.1f} s",
      k, width, r.tv_lo, fmt::join(r.lo, " "), r.tv_hi, fmt::join(r.hi, " "),
      fmt::join(lo.expected, " "), fmt::join(hi.expected, " "), kSteps, r.seconds);
  return r;
}

TEST(Learning, FdpSamplesAllModesInTheRightProportions) {
  auto fdp = train_and_measure(4, 64);
  // The true mixture, independently of toy::evaluate: 0.9 [(1-o)/2, (1-o)/2, o/2, o/2] + 0.025.
  const std::vector<double> at_lo = {0.43, 0.43, 0.07, 0.07}, at_hi = {0.07, 0.07, 0.43, 0.43};
  for (int j = 0; j < toy::kModes; ++j) {
    EXPECT_NEAR(fdp.expected_lo[j], at_lo[j], 1e-6) << j;
    EXPECT_NEAR(fdp.expected_hi[j], at_hi[j], 1e-6) << j;
  }
  EXPECT_LT(fdp.tv_lo, kTolerance);
  EXPECT_LT(fdp.tv_hi, kTolerance);
  expect_every_mode_sampled(fdp.lo, at_lo, "o = 0.1");
  expect_every_mode_sampled(fdp.hi, at_hi, "o = 0.9");
  // DP baseline with the same parameter budget (K = 1, width 160: 137k vs 141k parameters): it
  // too must learn the o-dependent mixture, within its own (looser) bound.
  auto dp = train_and_measure(1, toy::matched_width(4, 64));
  EXPECT_LT(dp.tv_lo, kBaselineTolerance);
  EXPECT_LT(dp.tv_hi, kBaselineTolerance);
  expect_every_mode_sampled(dp.lo, at_lo, "o = 0.1 (DP)");
  expect_every_mode_sampled(dp.hi, at_hi, "o = 0.9 (DP)");
  RecordProperty("fdp_tv", std::to_string((fdp.tv_lo + fdp.tv_hi) / 2));
  RecordProperty("dp_tv", std::to_string((dp.tv_lo + dp.tv_hi) / 2));
}

}  // namespace
}  // namespace fdp::policy
