#pragma once
// A synthetic multimodal task with a known answer, for the learning test, benchmarks and
// the quickstart: the observation is a scalar o in [0, 1]; the action chunk is constant at
// one of four well-separated 2-D mode centres (+-0.5, +-0.5) plus N(0, 0.03^2) noise, the mode
// drawn with probabilities that depend on o:
//   p(o) = [0.5 (1 - o), 0.5 (1 - o), 0.5 o, 0.5 o] for modes (-,-), (-,+), (+,-), (+,+)
// mixed with 0.1 of the uniform distribution, so every mode keeps some mass.
#include <torch/torch.h>

#include <functional>

#include "fdp/policy_config.pb.h"
#include "policy/policy.h"

namespace fdp::policy::toy {

inline constexpr int64_t kModes = 4;

torch::Tensor mode_centres();                              // [4, 2]
torch::Tensor mode_probabilities(const torch::Tensor& o);  // [N] -> [N, 4]

// A small FDP config for the task: K residual-MLP components of the given width.
pb::PolicyConfig config(int64_t k, int64_t width, int64_t depth = 2);

// Same parameter budget for a K=1 baseline: the width (multiple of 8) whose single component
// holds about as many parameters as k components of `width`.
int64_t matched_width(int64_t k, int64_t width);

// Fits the normaliser on 4096 windows, then trains `steps` steps at `batch`, drawing from a
// generator seeded with `seed`; `on_step(step, loss)` after each step.
void train(Policy& policy, int64_t steps, int64_t batch, uint64_t seed,
           const std::function<void(int64_t, double)>& on_step = {});

// n demonstration windows; o uniform in [0, 1].
TrainBatch sample_batch(const pb::PolicyConfig& config, int64_t n, torch::Generator& gen);

// Observation history of one scalar o for `n` samples.
Observation observation(double o, int64_t n, const pb::PolicyConfig& config);

// Nearest mode of each sampled chunk (mean over the horizon): [N, H, 2] -> [N].
torch::Tensor assign_modes(const torch::Tensor& actions);

// Empirical mode frequencies of `n` samples at o, and their total-variation distance to the
// true probabilities.
struct ModeFit {
  std::vector<double> empirical, expected;
  double total_variation = 0;
};
ModeFit evaluate(Policy& policy, double o, int64_t n, uint64_t seed,
                 const ActOptions& options = {});

}  // namespace fdp::policy::toy
