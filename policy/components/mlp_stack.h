#pragma once
// Residual MLP epsilon-predictor over the flattened action chunk, FiLM-conditioned on the
// diffusion-step embedding and c. K copies evaluated as batched matmuls.
#include "policy/components/component_stack.h"
#include "policy/nn/stacked_layers.h"

namespace fdp::policy {

class MlpStack : public ComponentStack {
 public:
  MlpStack(const pb::ComponentConfig& config, const ComponentShape& shape, int64_t k);
  torch::Tensor forward(const torch::Tensor& x, const torch::Tensor& timesteps,
                        const torch::Tensor& cond) override;

 private:
  struct Block {
    nn::StackedLayerNorm norm{nullptr};
    nn::StackedLinear film{nullptr}, fc1{nullptr}, fc2{nullptr};
  };
  int64_t step_dim_;
  nn::StackedLinear step1_{nullptr}, step2_{nullptr}, in_{nullptr}, out_{nullptr};
  nn::StackedLayerNorm out_norm_{nullptr};
  std::vector<Block> blocks_;
};

}  // namespace fdp::policy
