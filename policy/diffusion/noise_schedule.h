#pragma once
// DDPM / DDIM noise schedules and reverse steps, with the conventions of the reference
// implementations (diffusers' DDPMScheduler / DDIMScheduler as Diffusion Policy uses them):
// squaredcos_cap_v2 or linear betas, epsilon prediction, clip_sample, DDPM "fixed_small"
// variance, DDIM eta = 0 with set_alpha_to_one, "leading" timestep spacing.
// The schedule is an immutable description: coefficients in double precision.
#include <torch/torch.h>

#include <cstdint>
#include <vector>

#include "fdp/policy_config.pb.h"

namespace fdp::policy {

class NoiseSchedule {
 public:
  explicit NoiseSchedule(const pb::SchedulerConfig& config);

  const pb::SchedulerConfig& config() const { return config_; }
  int64_t train_steps() const { return static_cast<int64_t>(betas_.size()); }
  const std::vector<double>& betas() const { return betas_; }
  const std::vector<double>& alphas_cumprod() const { return alphas_cumprod_; }

  // Timesteps visited at inference with n steps, descending ("leading" spacing).
  std::vector<int64_t> timesteps(int64_t n) const;

  // Forward process: sqrt(abar_t) x0 + sqrt(1 - abar_t) noise, per-sample timesteps [B].
  torch::Tensor add_noise(const torch::Tensor& x0, const torch::Tensor& noise,
                          const torch::Tensor& timesteps) const;

  // x_{prev} from x_t and the predicted noise; prev_t < 0 means the final step.
  torch::Tensor ddim_step(const torch::Tensor& x, const torch::Tensor& eps, int64_t t,
                          int64_t prev_t) const;
  // DDPM; `noise` (same shape as x) is used only when t > 0.
  torch::Tensor ddpm_step(const torch::Tensor& x, const torch::Tensor& eps, int64_t t,
                          int64_t prev_t, const torch::Tensor& noise) const;

 private:
  torch::Tensor predict_x0(const torch::Tensor& x, const torch::Tensor& eps, double abar) const;

  pb::SchedulerConfig config_;
  std::vector<double> betas_, alphas_cumprod_;
  double final_alpha_cumprod_;
};

}  // namespace fdp::policy
