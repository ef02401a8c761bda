#pragma once
// Diffusion Policy's ConditionalUnet1D (FiLM scale+bias after the first conv of each residual
// block, sinusoidal step embedding -> Linear(d,4d) -> Mish -> Linear(4d,d), global
// conditioning = concat(step embedding, c); down: 2 residual blocks + Conv1d(k3,s2); up:
// 2 residual blocks + ConvTranspose1d(k4,s2)). K copies run as grouped convolutions.
#include "policy/components/component_stack.h"
#include "policy/nn/kernels.h"
#include "policy/nn/stacked_layers.h"

#include <map>

namespace fdp::policy {

std::vector<int64_t> unet_down_dims(const pb::Unet1dComponentConfig& config);

class Unet1dStack : public ComponentStack {
 public:
  Unet1dStack(const pb::ComponentConfig& config, const ComponentShape& shape, int64_t k);
  torch::Tensor forward(const torch::Tensor& x, const torch::Tensor& timesteps,
                        const torch::Tensor& cond) override;
  // Inference: the FiLM of every residual block splits into a c term (once per request) and a
  // step term (once per timestep, cached); at batch <= 8 the network runs on nn/kernels.h.
  std::unique_ptr<RequestCache> prepare(const torch::Tensor& cond) override;
  torch::Tensor forward_prepared(const torch::Tensor& x, int64_t timestep,
                                 const torch::Tensor& cond, RequestCache* cache) override;
  torch::Tensor forward_prepared_rows(const torch::Tensor& x, const std::vector<int64_t>& timesteps,
                                      const torch::Tensor& cond, RequestCache* cache) override;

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
  // Every residual block in evaluation order: down (two per level), mid, up (two per level).
  std::vector<ResBlock*> res_blocks();
  using StepTerms = std::vector<torch::Tensor>;  // [K, 1, 2C] per residual block
  StepTerms step_terms(int64_t timestep);
  // Drops the step cache and the packed weights when the weights moved.
  void drop_stale();
  const StepTerms& step_terms_at(int64_t timestep);  // cached
  // `step`: each row's step terms.
  torch::Tensor run_kernels(const torch::Tensor& x, const std::vector<const StepTerms*>& step,
                            const std::vector<torch::Tensor>& cond,
                            const std::vector<int64_t>& rows);

  struct PackedRes {
    nn::PackedConv1d conv0, conv1, residual;  // residual.taps empty: identity
  };
  void pack_weights();
  std::vector<std::vector<PackedRes>> packed_res_;
  // Per component: every residual block, the down/up-sampling convolutions per level (taps
  // empty on the last down level), the final convolutions. Valid like the step cache.
  std::vector<std::vector<nn::PackedConv1d>> packed_down_, packed_up_;
  std::vector<nn::PackedConv1d> packed_final_block_, packed_final_conv_;
  std::map<int64_t, StepTerms> step_cache_;  // valid until weights_moved()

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
