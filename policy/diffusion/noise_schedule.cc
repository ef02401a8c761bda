#include "policy/diffusion/noise_schedule.h"

#include <cmath>

#include "common/error.h"

namespace fdp::policy {

NoiseSchedule::NoiseSchedule(const pb::SchedulerConfig& config) : config_(config) {
  const int64_t n = config.train_steps();
  if (n < 2) fail("scheduler: train_steps must be >= 2, got {}", n);
  if (config.beta_schedule() == "squaredcos_cap_v2") {
    auto abar = [](double t) {
      const double v = std::cos((t + 0.008) / 1.008 * M_PI / 2);
      return v * v;
    };
    for (int64_t i = 0; i < n; ++i) {
      const double t1 = double(i) / n, t2 = double(i + 1) / n;
      betas_.push_back(std::min(1.0 - abar(t2) / abar(t1), 0.999));
    }
  } else if (config.beta_schedule() == "linear") {
    for (int64_t i = 0; i < n; ++i) {
      betas_.push_back(config.beta_start() +
                       (config.beta_end() - config.beta_start()) * i / (n - 1));
    }
  } else {
    fail("scheduler: unknown beta_schedule '{}' (expected squaredcos_cap_v2 or linear)",
         config.beta_schedule());
  }
  double prod = 1.0;
  for (double b : betas_) {
    prod *= 1.0 - b;
    alphas_cumprod_.push_back(prod);
  }
  final_alpha_cumprod_ = config.set_alpha_to_one() ? 1.0 : alphas_cumprod_[0];
}

std::vector<int64_t> NoiseSchedule::timesteps(int64_t n) const {
  if (n < 1 || n > train_steps()) {
    fail("scheduler: inference steps must be in [1, {}], got {}", train_steps(), n);
  }
  const int64_t ratio = train_steps() / n;
  std::vector<int64_t> out;
  for (int64_t i = n - 1; i >= 0; --i) out.push_back(i * ratio);
  return out;
}

torch::Tensor NoiseSchedule::add_noise(const torch::Tensor& x0, const torch::Tensor& noise,
                                       const torch::Tensor& timesteps) const {
  auto abar = torch::tensor(alphas_cumprod_, torch::kFloat64)
                  .index_select(0, timesteps)
                  .to(torch::kFloat32);
  std::vector<int64_t> shape(x0.dim(), 1);
  shape[0] = x0.size(0);
  abar = abar.view(shape);
  return abar.sqrt() * x0 + (1 - abar).sqrt() * noise;
}

torch::Tensor NoiseSchedule::predict_x0(const torch::Tensor& x, const torch::Tensor& eps,
                                        double abar) const {
  auto x0 = (x - std::sqrt(1 - abar) * eps) / std::sqrt(abar);
  if (config_.clip_sample()) x0 = x0.clamp(-config_.clip_range(), config_.clip_range());
  return x0;
}

torch::Tensor NoiseSchedule::ddim_step(const torch::Tensor& x, const torch::Tensor& eps, int64_t t,
                                       int64_t prev_t) const {
  const double a_t = alphas_cumprod_.at(t);
  const double a_prev = prev_t >= 0 ? alphas_cumprod_.at(prev_t) : final_alpha_cumprod_;
  auto x0 = predict_x0(x, eps, a_t);
  return std::sqrt(a_prev) * x0 + std::sqrt(1 - a_prev) * eps;
}

torch::Tensor NoiseSchedule::ddpm_step(const torch::Tensor& x, const torch::Tensor& eps, int64_t t,
                                       int64_t prev_t, const torch::Tensor& noise) const {
  const double a_t = alphas_cumprod_.at(t);
  const double a_prev = prev_t >= 0 ? alphas_cumprod_.at(prev_t) : 1.0;
  const double beta_t = 1 - a_t, beta_prev = 1 - a_prev;
  const double cur_alpha = a_t / a_prev, cur_beta = 1 - cur_alpha;
  auto x0 = predict_x0(x, eps, a_t);
  auto mean = (std::sqrt(a_prev) * cur_beta / beta_t) * x0 +
              (std::sqrt(cur_alpha) * beta_prev / beta_t) * x;
  if (t == 0) return mean;
  const double variance = std::max(beta_prev / beta_t * cur_beta, 1e-20);
  return mean + std::sqrt(variance) * noise;
}

}  // namespace fdp::policy
