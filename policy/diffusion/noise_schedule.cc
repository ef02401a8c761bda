#include "policy/diffusion/noise_schedule.h"

#include <algorithm>
#include <cmath>

#include "common/error.h"
#include "policy/nn/stacked_layers.h"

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

namespace {

// One reverse step as a single loop: x0 = clip((x - c.e eps) / c.f), then
// c.x0 x0 + c.x x + c.eps eps + c.noise noise. A step on a chunk costs a dozen LibTorch
// operators otherwise, each more than the arithmetic of the whole chunk.
struct StepCoefficients {
  float e, f, x0, x, eps, noise;
  bool clip;
  float clip_range;
};

bool loop_step_applies(const torch::Tensor& x, const torch::Tensor& eps,
                       const torch::Tensor& noise) {
  auto plain = [&](const torch::Tensor& t) {
    return t.scalar_type() == torch::kFloat32 && t.is_contiguous() && t.sizes() == x.sizes();
  };
  return nn::kernels_apply() && plain(x) && plain(eps) && (!noise.defined() || plain(noise));
}

torch::Tensor loop_step(const torch::Tensor& x, const torch::Tensor& eps,
                        const torch::Tensor& noise, const StepCoefficients& c) {
  auto out = torch::empty_like(x);
  const float *xp = x.data_ptr<float>(), *ep = eps.data_ptr<float>();
  const float* np = noise.defined() ? noise.data_ptr<float>() : nullptr;
  float* op = out.data_ptr<float>();
  for (int64_t i = 0, n = x.numel(); i < n; ++i) {
    float x0 = (xp[i] - c.e * ep[i]) / c.f;
    if (c.clip) x0 = std::min(std::max(x0, -c.clip_range), c.clip_range);
    float v = c.x0 * x0 + c.x * xp[i] + c.eps * ep[i];
    if (np) v += c.noise * np[i];
    op[i] = v;
  }
  return out;
}

}  // namespace

torch::Tensor NoiseSchedule::ddim_step(const torch::Tensor& x, const torch::Tensor& eps, int64_t t,
                                       int64_t prev_t) const {
  const double a_t = alphas_cumprod_.at(t);
  const double a_prev = prev_t >= 0 ? alphas_cumprod_.at(prev_t) : final_alpha_cumprod_;
  if (loop_step_applies(x, eps, {})) {
    return loop_step(
        x, eps, {},
        {float(std::sqrt(1 - a_t)), float(std::sqrt(a_t)), float(std::sqrt(a_prev)), 0.f,
         float(std::sqrt(1 - a_prev)), 0.f, config_.clip_sample(), float(config_.clip_range())});
  }
  auto x0 = predict_x0(x, eps, a_t);
  return std::sqrt(a_prev) * x0 + std::sqrt(1 - a_prev) * eps;
}

torch::Tensor NoiseSchedule::ddpm_step(const torch::Tensor& x, const torch::Tensor& eps, int64_t t,
                                       int64_t prev_t, const torch::Tensor& noise) const {
  const double a_t = alphas_cumprod_.at(t);
  const double a_prev = prev_t >= 0 ? alphas_cumprod_.at(prev_t) : 1.0;
  const double beta_t = 1 - a_t, beta_prev = 1 - a_prev;
  const double cur_alpha = a_t / a_prev, cur_beta = 1 - cur_alpha;
  const double c_x0 = std::sqrt(a_prev) * cur_beta / beta_t;
  const double c_x = std::sqrt(cur_alpha) * beta_prev / beta_t;
  const double sigma = t == 0 ? 0.0 : std::sqrt(std::max(beta_prev / beta_t * cur_beta, 1e-20));
  const torch::Tensor z = t == 0 ? torch::Tensor() : noise;
  if (loop_step_applies(x, eps, z)) {
    return loop_step(x, eps, z,
                     {float(std::sqrt(1 - a_t)), float(std::sqrt(a_t)), float(c_x0), float(c_x),
                      0.f, float(sigma), config_.clip_sample(), float(config_.clip_range())});
  }
  auto x0 = predict_x0(x, eps, a_t);
  auto mean = c_x0 * x0 + c_x * x;
  if (t == 0) return mean;
  return mean + sigma * noise;
}

}  // namespace fdp::policy
