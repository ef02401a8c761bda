#pragma once
// The denoising loop over a score-function interface, and the composition of component
// scores: eps(a^k, c, k) = sum_i w_i eps_i(a^k, c, k). The router weights are computed once
// per request (before the loop) and reused at every step. The same loop drives in-process
// components (LocalScoreFunction) and, later, remote actors over DDS.
#include <torch/torch.h>

#include <cstdint>
#include <vector>

#include "policy/diffusion/noise_schedule.h"

namespace fdp::policy {

// Evaluates the given components on a batch: x [B, H, A], cond [B, C], one timestep for the
// whole batch -> eps [n, B, H, A], in the order of `components`.
struct ComponentPlan;

class ScoreFunction {
 public:
  virtual ~ScoreFunction() = default;
  // Called once per request before the first step: c and the components are fixed for the
  // whole request, so implementations may precompute what depends on them alone.
  virtual void prepare(const torch::Tensor& cond, const std::vector<int64_t>& components) {}
  virtual torch::Tensor operator()(const torch::Tensor& x, int64_t timestep,
                                   const torch::Tensor& cond,
                                   const std::vector<int64_t>& components) = 0;
  // One denoising step's composed score sum_i w_i eps_i over the plan (what sample() uses).
  // The default evaluates operator() and composes with plan.weights; a remote score function
  // overrides it to leave out components that did not answer and renormalise the others.
  virtual torch::Tensor compose_step(const torch::Tensor& x, int64_t timestep,
                                     const torch::Tensor& cond, const ComponentPlan& plan);
};

// Which components a request evaluates, and each sample's weight on them.
struct ComponentPlan {
  std::vector<int64_t> components;  // ascending global indices
  torch::Tensor weights;            // [B, components.size()]
};

// Top-k partial reconstruction and lesions: per sample keep the top_k largest weights among
// the components not masked (top_k <= 0: all unmasked), renormalise to sum 1 when
// `renormalise` (softmax mode), and evaluate the union over the batch. Masked components are
// never in the plan. Throws if the mask leaves nothing or names an unknown component.
ComponentPlan plan_components(const torch::Tensor& weights, int64_t top_k,
                              const std::vector<int64_t>& mask, bool renormalise);

// sum_i w[b, i] eps[i, b] -> [B, H, A].
torch::Tensor compose(const torch::Tensor& eps, const torch::Tensor& weights);

// Gaussian noise for a batch made of requests with their own seeds: segment j covers
// `counts[j]` consecutive samples and draws from a generator seeded with `seeds[j]`, so a
// request gets the same noise whether it is sampled alone or batched with others.
class SeededNoise {
 public:
  SeededNoise(const std::vector<uint64_t>& seeds, const std::vector<int64_t>& counts);
  torch::Tensor draw(int64_t horizon, int64_t action_dim);  // [sum(counts), H, A]

 private:
  std::vector<torch::Generator> gens_;
  std::vector<int64_t> counts_;
};

enum class SamplerKind { kDdim, kDdpm };

// Runs the reverse process from a^K ~ N(0, I) (drawn from `noise`) for `steps` steps.
torch::Tensor sample(const NoiseSchedule& schedule, SamplerKind kind, int64_t steps,
                     ScoreFunction& score, const torch::Tensor& cond, const ComponentPlan& plan,
                     SeededNoise& noise, int64_t horizon, int64_t action_dim);

}  // namespace fdp::policy
