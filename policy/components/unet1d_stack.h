#pragma once
// Diffusion Policy's ConditionalUnet1D (FiLM scale+bias after the first conv of each residual
// block, sinusoidal step embedding -> Linear(d,4d) -> Mish -> Linear(4d,d), global
// conditioning = concat(step embedding, c); down: 2 residual blocks + Conv1d(k3,s2); up:
// 2 residual blocks + ConvTranspose1d(k4,s2)). K copies run as grouped convolutions.
#include "policy/components/component_stack.h"
#include "policy/nn/stacked_layers.h"

namespace fdp::policy {

std::vector<int64_t> unet_down_dims(const pb::Unet1dComponentConfig& config);

class Unet1dStack : public ComponentStack {
 public:
  Unet1dStack(const pb::ComponentConfig& config, const ComponentShape& shape, int64_t k);
  torch::Tensor forward(const torch::Tensor& x, const torch::Tensor& timesteps,
                        const torch::Tensor& cond) override;

  // Conv1d -> GroupNorm -> Mish, stacked.
  struct ConvBlock {
    nn::StackedConv1d conv{nullptr};
    nn::StackedGroupNorm norm{nullptr};
    torch::Tensor operator()(const torch::Tensor& x) { return nn::mish(norm(conv(x))); }
  };
  struct ResBlock {
    ConvBlock block0, block1;
    nn::StackedLinear film{nullptr};
    nn::StackedConv1d residual{nullptr};  // 1x1 when channels change, else identity
    int64_t out_channels = 0;
  };

 private:
  ResBlock make_res(const std::string& name, int64_t in, int64_t out);
  ConvBlock make_conv(const std::string& name, int64_t in, int64_t out);
  torch::Tensor run_res(ResBlock& r, const torch::Tensor& x, const torch::Tensor& global);

  int64_t step_dim_, kernel_, groups_;
  nn::StackedLinear step1_{nullptr}, step2_{nullptr};
  std::vector<std::pair<ResBlock, ResBlock>> down_, up_;
  std::vector<nn::StackedConv1d> downsample_;  // nullptr on the last level
  std::vector<nn::StackedConvTranspose1d> upsample_;
  std::vector<ResBlock> mid_;
  ConvBlock final_block_;
  nn::StackedConv1d final_conv_{nullptr};
};

}  // namespace fdp::policy
