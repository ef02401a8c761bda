// Learning test: on a synthetic task whose answer is known — 2-D actions from four
// well-separated modes whose mixture depends on a 1-D observation — a trained FDP (K = 4)
// samples every mode in the right proportions. The same measure is reported for DP (K = 1
// with about the same parameter budget).
#include <gtest/gtest.h>

#include "common/log.h"
#include "policy/policy.h"
#include "policy/toy_task.h"

namespace fdp::policy {
namespace {

constexpr int kSteps = 1500;
constexpr int kSamples = 1000;
// Total-variation tolerance: sampling noise alone (1000 samples, 4 modes) has a TV of about
// 0.02 on average; 0.12 allows for model error while rejecting a collapsed or wrong mixture
// (a policy that ignores o would be at 0.27 at o = 0.1 and 0.9; one mode lost costs >= 0.07).
// Sampled with DDPM over all 100 training steps: 10-step DDIM flattens the mixture
// noticeably on this task (TV 0.08 vs 0.05 for the same weights; see docs/policy.md).
constexpr double kTolerance = 0.12;

struct Result {
  double tv_lo, tv_hi, seconds;
  std::vector<double> lo, hi;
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
  EXPECT_LT(fdp.tv_lo, kTolerance);
  EXPECT_LT(fdp.tv_hi, kTolerance);
  for (int j = 0; j < 4; ++j) {
    EXPECT_GT(fdp.lo[j], 0.0) << "mode " << j << " never sampled at o = 0.1";
    EXPECT_GT(fdp.hi[j], 0.0) << "mode " << j << " never sampled at o = 0.9";
  }
  // DP baseline with the same parameter budget (K = 1, width 160: 137k vs 141k parameters).
  // Reported, not asserted: it is the comparison.
  auto dp = train_and_measure(1, toy::matched_width(4, 64));
  RecordProperty("fdp_tv", std::to_string((fdp.tv_lo + fdp.tv_hi) / 2));
  RecordProperty("dp_tv", std::to_string((dp.tv_lo + dp.tv_hi) / 2));
}

}  // namespace
}  // namespace fdp::policy
