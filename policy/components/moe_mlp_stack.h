#pragma once
// The mixture-of-experts baseline (SDP / MoDE style: experts inside one network): MlpStack's
// residual trunk, each block's feed-forward part (fc1, FiLM, Mish, fc2) held E times, mixed by
// the block's gate softmax(Linear(mish(cat(step embedding, c)))) over the experts (top_k > 0:
// softmax over the k largest logits, the rest weigh 0). K copies of the whole network are
// stacked like every other architecture; the MoE baseline itself is one of them (K = 1).
// Inference runs on LibTorch (no nn/kernels.h path): it is a baseline, not a serving default.
#include "policy/components/component_stack.h"
#include "policy/nn/stacked_layers.h"

namespace fdp::policy {

class MoeMlpStack : public ComponentStack {
 public:
  MoeMlpStack(const pb::ComponentConfig& config, const ComponentShape& shape, int64_t k);
  torch::Tensor forward(const torch::Tensor& x, const torch::Tensor& timesteps,
                        const torch::Tensor& cond) override;
  // Each block's gate weights [K, B, E] for these inputs (what forward mixes the experts with).
  std::vector<torch::Tensor> gates(const torch::Tensor& timesteps, const torch::Tensor& cond);

 private:
  torch::Tensor gate_input(const torch::Tensor& timesteps, const torch::Tensor& cond);
  torch::Tensor gate(size_t block, const torch::Tensor& input);  // [K, B, E]

  struct Block {
    nn::StackedLayerNorm norm{nullptr};
    nn::StackedLinear film{nullptr}, gate{nullptr};
    nn::StackedExpertLinear fc1{nullptr}, fc2{nullptr};
  };
  int64_t step_dim_, experts_, top_k_;
  nn::StackedLinear step1_{nullptr}, step2_{nullptr}, in_{nullptr}, out_{nullptr};
  nn::StackedLayerNorm out_norm_{nullptr};
  std::vector<Block> blocks_;
};

}  // namespace fdp::policy
