#include "policy/diffusion/sampler.h"

#include <ATen/CPUGeneratorImpl.h>

#include <algorithm>
#include <set>

#include "common/error.h"
#include "policy/diffusion/compose.h"
#include "policy/nn/stacked_layers.h"

namespace fdp::policy {

ComponentPlan plan_components(const torch::Tensor& weights, int64_t top_k,
                              const std::vector<int64_t>& mask, bool renormalise) {
  const int64_t b = weights.size(0), k = weights.size(1);
  auto keep = torch::ones({b, k}, torch::kBool);
  for (auto m : mask) {
    if (m < 0 || m >= k) fail("mask names component {}, but the policy has {} components", m, k);
    keep.index_put_({torch::indexing::Slice(), m}, false);
  }
  const int64_t live = k - static_cast<int64_t>(std::set<int64_t>(mask.begin(), mask.end()).size());
  if (live == 0) fail("mask {} leaves no component to evaluate", fmt::join(mask, ","));
  if (top_k > 0 && top_k < live) {
    // Rank only unmasked components: masked ones get -inf.
    auto ranked = weights.masked_fill(keep.logical_not(), -std::numeric_limits<float>::infinity());
    auto top = std::get<1>(ranked.topk(top_k, 1));
    keep = torch::zeros({b, k}, torch::kBool).scatter(1, top, true);
  }
  auto any = keep.any(0);
  ComponentPlan plan;
  for (int64_t i = 0; i < k; ++i) {
    if (any[i].item<bool>()) plan.components.push_back(i);
  }
  auto index = torch::tensor(plan.components, torch::kInt64);
  auto w = weights.masked_fill(keep.logical_not(), 0.0).index_select(1, index);
  if (renormalise) w = w / w.sum(1, true);
  plan.weights = w;
  return plan;
}

torch::Tensor ScoreFunction::compose_step(const torch::Tensor& x, int64_t timestep,
                                          const torch::Tensor& cond, const ComponentPlan& plan) {
  return compose((*this)(x, timestep, cond, plan.components), plan.weights);
}

torch::Tensor compose(const torch::Tensor& eps, const torch::Tensor& weights) {
  // eps [n, B, H, A], weights [B, n]
  const bool loop = nn::kernels_apply() && eps.scalar_type() == torch::kFloat32 &&
                    weights.scalar_type() == torch::kFloat32 && eps.is_contiguous() &&
                    weights.is_contiguous() && eps.dim() == 4 && weights.dim() == 2 &&
                    weights.size(0) == eps.size(1) && weights.size(1) == eps.size(0);
  if (!loop) return (eps * weights.t().unsqueeze(-1).unsqueeze(-1)).sum(0);
  // The same sum as one loop (four operators otherwise, at every denoising step).
  const int64_t n = eps.size(0), b = eps.size(1), chunk = eps.size(2) * eps.size(3);
  auto out = torch::empty({b, eps.size(2), eps.size(3)}, torch::kFloat32);
  std::vector<const float*> parts(n);
  for (int64_t i = 0; i < n; ++i) parts[i] = eps.data_ptr<float>() + i * b * chunk;
  compose_into(parts.data(), n, weights.data_ptr<float>(), b, chunk, out.data_ptr<float>());
  return out;
}

void compose_into(const float* const* eps, int64_t n, const float* weights, int64_t rows,
                  int64_t chunk, float* out) {
  std::fill(out, out + rows * chunk, 0.f);
  for (int64_t i = 0; i < n; ++i) {
    for (int64_t r = 0; r < rows; ++r) {
      const float w = weights[r * n + i];
      const float* e = eps[i] + r * chunk;
      float* o = out + r * chunk;
      for (int64_t j = 0; j < chunk; ++j) o[j] += w * e[j];
    }
  }
}

SeededNoise::SeededNoise(const std::vector<uint64_t>& seeds, const std::vector<int64_t>& counts)
    : counts_(counts) {
  FDP_ASSERT(seeds.size() == counts.size(), "{} seeds for {} segments", seeds.size(),
             counts.size());
  for (auto s : seeds) gens_.push_back(at::make_generator<at::CPUGeneratorImpl>(s));
}

torch::Tensor SeededNoise::draw(int64_t horizon, int64_t action_dim) {
  std::vector<torch::Tensor> parts;
  for (size_t j = 0; j < gens_.size(); ++j) {
    parts.push_back(torch::randn({counts_[j], horizon, action_dim}, gens_[j], torch::kFloat32));
  }
  return parts.size() == 1 ? parts[0] : torch::cat(parts, 0);
}

torch::Tensor sample(const NoiseSchedule& schedule, SamplerKind kind, int64_t steps,
                     ScoreFunction& score, const torch::Tensor& cond, const ComponentPlan& plan,
                     SeededNoise& noise, int64_t horizon, int64_t action_dim) {
  torch::NoGradGuard no_grad;
  auto x = noise.draw(horizon, action_dim);
  const auto ts = schedule.timesteps(steps);
  const int64_t ratio = schedule.train_steps() / steps;
  score.prepare(cond, plan.components);
  for (size_t i = 0; i < ts.size(); ++i) {
    const int64_t t = ts[i], prev = t - ratio;
    auto eps = score.compose_step(x, t, cond, plan);
    if (kind == SamplerKind::kDdim) {
      x = schedule.ddim_step(x, eps, t, prev);
    } else {
      auto z = t > 0 ? noise.draw(horizon, action_dim) : torch::Tensor();
      x = schedule.ddpm_step(x, eps, t, prev, z);
    }
  }
  return x;
}

}  // namespace fdp::policy
