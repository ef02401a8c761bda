#pragma once
// AdamW whose updates can be restricted to rows of stacked parameters (the components of a
// stack that are not frozen). A frozen row is left bitwise unchanged — including by weight
// decay — and a fully frozen tensor is not in the optimiser at all.
#include <torch/torch.h>

#include <map>
#include <string>
#include <utility>
#include <vector>

#include "fdp/policy_config.pb.h"

namespace fdp::policy {

struct TrainableTensor {
  torch::Tensor param;
  torch::Tensor row_mask;  // [rows] bool over dim 0; undefined: the whole tensor trains
  bool encoder = false;    // uses the encoder learning rate
  std::string name;        // stable across rebuilds: "<module or group>/<parameter>"
};

// AdamW's state, kept apart from the optimiser so that it survives a rebuild (freezing or
// unfreezing a component changes the masks, not the moments) and is saved with checkpoints.
struct AdamMoments {
  std::map<std::string, std::pair<torch::Tensor, torch::Tensor>> mv;  // name -> (m, v)
  int64_t steps = 0;                                                  // bias-correction count
};

class MaskedAdamW {
 public:
  // Moments of a tensor come from `moments` when there is an entry of the same shape, else
  // start at zero; step() updates them there.
  MaskedAdamW(std::vector<TrainableTensor> tensors, const pb::OptimizerConfig& config,
              AdamMoments& moments);

  // Zeroes gradients of frozen rows, clips the global norm, and applies one update with the
  // learning-rate multiplier `lr_scale`. Returns the pre-clip gradient norm.
  double step(double lr_scale);
  void zero_grad();
  const std::vector<TrainableTensor>& tensors() const { return tensors_; }
  int64_t steps() const { return moments_.steps; }

 private:
  std::vector<TrainableTensor> tensors_;
  std::vector<std::pair<torch::Tensor, torch::Tensor>*> mv_;  // entries of moments_.mv
  pb::OptimizerConfig config_;
  AdamMoments& moments_;
};

// Linear warm-up to 1, then cosine decay to 0 over total_steps (0: constant).
double lr_multiplier(const pb::OptimizerConfig& config, int64_t step);

// Diffusion Policy's EMA decay at optimisation step `step` (1-based):
// 1 - (1 + (step - 1) / inv_gamma)^-power, 0 for the first step, at most max_decay.
double ema_decay(const pb::EmaConfig& config, int64_t step);

// ema = decay * ema + (1 - decay) * param, on the trainable rows only.
void ema_update(const std::vector<TrainableTensor>& ema, const std::vector<TrainableTensor>& live,
                double decay);

// Broadcastable view of a row mask for a tensor of the given rank.
torch::Tensor expand_row_mask(const torch::Tensor& mask, int64_t rank);

}  // namespace fdp::policy
