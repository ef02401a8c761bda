#pragma once
// Residual MLP epsilon-predictor over the flattened action chunk, FiLM-conditioned on the
// diffusion-step embedding and c. K copies evaluated as batched matmuls.
#include "policy/components/component_stack.h"
#include "policy/nn/kernels.h"
#include "policy/nn/stacked_layers.h"

#include <map>

namespace fdp::policy {

class MlpStack : public ComponentStack {
 public:
  MlpStack(const pb::ComponentConfig& config, const ComponentShape& shape, int64_t k);
  torch::Tensor forward(const torch::Tensor& x, const torch::Tensor& timesteps,
                        const torch::Tensor& cond) override;
  std::unique_ptr<RequestCache> prepare(const torch::Tensor& cond) override;
  torch::Tensor forward_prepared(const torch::Tensor& x, int64_t timestep,
                                 const torch::Tensor& cond, RequestCache* cache) override;
  torch::Tensor forward_prepared_rows(const torch::Tensor& x, const std::vector<int64_t>& timesteps,
                                      const torch::Tensor& cond, RequestCache* cache) override;

 private:
  // FiLM input is mish(cat(step embedding, c)), so each block's FiLM is a step term plus a
  // c term: the c term is computed once per request, the step term once per timestep.
  std::vector<torch::Tensor> step_terms(const torch::Tensor& timesteps);  // [K, B|1, 2W] each
  std::vector<torch::Tensor> cond_terms(const torch::Tensor& cond);       // [K, B, 2W] each
  torch::Tensor trunk(const torch::Tensor& x, const std::vector<torch::Tensor>& step,
                      const std::vector<torch::Tensor>& cond);
  // The same trunk on nn/kernels.h over the parameters' memory: inference, a few rows; `step`
  // holds each row's step terms ([K, 1, 2W] each).
  using StepTerms = std::vector<torch::Tensor>;
  torch::Tensor trunk_kernels(const torch::Tensor& x, const std::vector<const StepTerms*>& step,
                              const std::vector<torch::Tensor>& cond,
                              const std::vector<int64_t>& rows);
  // Drops the step cache and packed_ when the weights moved (once per evaluation: the check
  // walks every parameter).
  void drop_stale();
  const StepTerms& step_terms_at(int64_t timestep);  // cached
  // Step terms by timestep, valid until weights_moved().
  std::map<int64_t, StepTerms> step_cache_;
  // The trunk's weight matrices packed for nn::packed_gemm, per component:
  // in, (fc1, fc2) per block, out. Same validity as the step cache.
  std::vector<nn::PackedMatrix> packed_;

  struct Block {
    nn::StackedLayerNorm norm{nullptr};
    nn::StackedLinear film{nullptr}, fc1{nullptr}, fc2{nullptr};
  };
  int64_t step_dim_, width_;
  nn::StackedLinear step1_{nullptr}, step2_{nullptr}, in_{nullptr}, out_{nullptr};
  nn::StackedLayerNorm out_norm_{nullptr};
  std::vector<Block> blocks_;
};

}  // namespace fdp::policy
