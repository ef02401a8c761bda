#pragma once
// Layers that hold K independent copies of their weights, stacked along a leading dimension,
// so K components of one architecture run as one batched computation (bmm, grouped conv)
// instead of K calls. Every parameter of every stacked layer has size K in dim 0, which is
// what lets ComponentStack slice, select and freeze components generically.
#include <torch/torch.h>

namespace fdp::policy::nn {

torch::Tensor mish(const torch::Tensor& x);

// Sinusoidal embedding of diffusion timesteps [B] -> [B, dim] (Diffusion Policy's).
torch::Tensor sinusoidal_embedding(const torch::Tensor& timesteps, int64_t dim);

// Up to this many rows, inference runs on nn::small_gemm instead of LibTorch (measured in
// bench/policy: OpenBLAS packs the whole weight matrix on every sgemm call).
inline constexpr int64_t kSmallGemmMaxRows = 8;

// K linear maps: x [K, N, in] -> [K, N, out]. At inference with a few rows (batch 1 is the
// common case) it runs as K small GEMMs on the parameters' memory (nn/kernels.h).
class StackedLinearImpl : public torch::nn::Module {
 public:
  StackedLinearImpl(int64_t k, int64_t in, int64_t out);
  torch::Tensor forward(const torch::Tensor& x);
  // x [K, N, in] times rows [begin, begin + len) of each weight, no bias.
  torch::Tensor forward_rows(const torch::Tensor& x, int64_t begin, int64_t len, bool with_bias);
  torch::Tensor weight, bias;  // [K, in, out], [K, 1, out]
};
TORCH_MODULE(StackedLinear);

// Diffusion Policy's step encoder, per component: fc2(mish(fc1(sinusoidal(t)))) [K, rows, S]
// for timesteps [rows] (fc1: S -> 4S, fc2: 4S -> S); every component architecture applies it.
torch::Tensor step_encoding(StackedLinear& fc1, StackedLinear& fc2, const torch::Tensor& timesteps,
                            int64_t dim, int64_t k);

// E linear maps in each of K components (a mixture of experts' feed-forward layers):
// x [K, E, N, in] -> [K, E, N, out].
class StackedExpertLinearImpl : public torch::nn::Module {
 public:
  StackedExpertLinearImpl(int64_t k, int64_t experts, int64_t in, int64_t out);
  torch::Tensor forward(const torch::Tensor& x);
  torch::Tensor weight, bias;  // [K, E, in, out], [K, E, 1, out]
};
TORCH_MODULE(StackedExpertLinear);

// Layer norm over the last dim with per-component affine: x [K, N, F].
class StackedLayerNormImpl : public torch::nn::Module {
 public:
  StackedLayerNormImpl(int64_t k, int64_t features);
  torch::Tensor forward(const torch::Tensor& x);
  torch::Tensor weight, bias;  // [K, 1, F]
};
TORCH_MODULE(StackedLayerNorm);

// K Conv1d as one grouped convolution: x [B, K*in, L] -> [B, K*out, L'].
class StackedConv1dImpl : public torch::nn::Module {
 public:
  StackedConv1dImpl(int64_t k, int64_t in, int64_t out, int64_t kernel, int64_t stride = 1,
                    int64_t padding = 0);
  torch::Tensor forward(const torch::Tensor& x);
  torch::Tensor weight, bias;  // [K, out, in, kernel], [K, out]
  int64_t k, stride, padding;
};
TORCH_MODULE(StackedConv1d);

// K ConvTranspose1d as one grouped transposed convolution.
class StackedConvTranspose1dImpl : public torch::nn::Module {
 public:
  StackedConvTranspose1dImpl(int64_t k, int64_t in, int64_t out, int64_t kernel, int64_t stride,
                             int64_t padding);
  torch::Tensor forward(const torch::Tensor& x);
  torch::Tensor weight, bias;  // [K, in, out, kernel], [K, out]
  int64_t k, stride, padding;
};
TORCH_MODULE(StackedConvTranspose1d);

// GroupNorm applied per component: x [B, K*C, L], `groups` groups inside each component.
class StackedGroupNormImpl : public torch::nn::Module {
 public:
  StackedGroupNormImpl(int64_t k, int64_t groups, int64_t channels);
  torch::Tensor forward(const torch::Tensor& x);
  torch::Tensor weight, bias;  // [K, C]
  int64_t k, groups;
};
TORCH_MODULE(StackedGroupNorm);

// Whether inference may leave LibTorch for nn/kernels.h: the kernels are enabled and no
// gradient is being recorded (the kernels have no backward). Callers add their own shape checks.
bool kernels_apply();

// The memory the inference kernels read: a contiguous float32 tensor's, and component k's
// slice of a stacked parameter [K, ...]. Anything else is a programming error (asserted).
const float* float_data(const torch::Tensor& t);
const float* row_data(const torch::Tensor& stacked, int64_t k);

// [B, K*C, L] <-> [B, K, C, L] helpers for per-component channel operations.
torch::Tensor split_components(const torch::Tensor& x, int64_t k);
torch::Tensor merge_components(const torch::Tensor& x);

}  // namespace fdp::policy::nn
