#include "policy/nn/stacked_layers.h"

#include <cmath>

#include "common/error.h"
#include "policy/nn/kernels.h"

namespace fdp::policy::nn {
namespace {

// PyTorch's default Linear/Conv initialisation: U(-1/sqrt(fan_in), 1/sqrt(fan_in)).
torch::Tensor uniform_init(at::IntArrayRef shape, int64_t fan_in) {
  const double bound = 1.0 / std::sqrt(static_cast<double>(fan_in));
  return torch::empty(shape).uniform_(-bound, bound);
}

}  // namespace

torch::Tensor mish(const torch::Tensor& x) { return x * torch::tanh(torch::softplus(x)); }

torch::Tensor sinusoidal_embedding(const torch::Tensor& timesteps, int64_t dim) {
  const int64_t half = dim / 2;
  const double scale = std::log(10000.0) / static_cast<double>(half - 1);
  auto freqs = torch::exp(torch::arange(half, torch::kFloat32) * -scale);
  auto args = timesteps.to(torch::kFloat32).unsqueeze(1) * freqs.unsqueeze(0);
  return torch::cat({args.sin(), args.cos()}, 1);
}

StackedLinearImpl::StackedLinearImpl(int64_t k, int64_t in, int64_t out) {
  weight = register_parameter("weight", uniform_init({k, in, out}, in));
  bias = register_parameter("bias", uniform_init({k, 1, out}, in));
}

torch::Tensor step_encoding(StackedLinear& fc1, StackedLinear& fc2, const torch::Tensor& timesteps,
                            int64_t dim, int64_t k) {
  auto temb = sinusoidal_embedding(timesteps, dim).unsqueeze(0).expand({k, timesteps.size(0), -1});
  return fc2(nn::mish(fc1(temb)));
}

StackedExpertLinearImpl::StackedExpertLinearImpl(int64_t k, int64_t experts, int64_t in,
                                                 int64_t out) {
  weight = register_parameter("weight", uniform_init({k, experts, in, out}, in));
  bias = register_parameter("bias", uniform_init({k, experts, 1, out}, in));
}

torch::Tensor StackedExpertLinearImpl::forward(const torch::Tensor& x) {
  return torch::matmul(x, weight) + bias;
}

namespace {

// y[k] = x[k] W[k][begin:begin+len, :] (+ b[k]), one small GEMM per component.
torch::Tensor stacked_small_gemm(const torch::Tensor& x, const torch::Tensor& weight,
                                 const torch::Tensor& bias, int64_t begin, int64_t len) {
  const int64_t k = x.size(0), n = x.size(1), out = weight.size(2);
  auto xc = x.contiguous();
  auto y = torch::empty({k, n, out}, torch::kFloat32);
  const float* xp = xc.data_ptr<float>();
  const float* wp = weight.data_ptr<float>();
  const float* bp = bias.defined() ? bias.data_ptr<float>() : nullptr;
  float* yp = y.data_ptr<float>();
  for (int64_t i = 0; i < k; ++i) {
    small_gemm(xp + i * n * len, n, wp + (i * weight.size(1) + begin) * out,
               bp ? bp + i * out : nullptr, yp + i * n * out, len, out);
  }
  return y;
}

bool use_small_gemm(const torch::Tensor& x) {
  return kernels_apply() && x.size(1) <= kSmallGemmMaxRows && x.scalar_type() == torch::kFloat32;
}

}  // namespace

torch::Tensor StackedLinearImpl::forward(const torch::Tensor& x) {
  if (use_small_gemm(x)) return stacked_small_gemm(x, weight, bias, 0, weight.size(1));
  return torch::baddbmm(bias, x, weight);
}

torch::Tensor StackedLinearImpl::forward_rows(const torch::Tensor& x, int64_t begin, int64_t len,
                                              bool with_bias) {
  if (use_small_gemm(x))
    return stacked_small_gemm(x, weight, with_bias ? bias : torch::Tensor(), begin, len);
  auto w = weight.narrow(1, begin, len);
  return with_bias ? torch::baddbmm(bias, x, w) : torch::bmm(x, w);
}

StackedLayerNormImpl::StackedLayerNormImpl(int64_t k, int64_t features) {
  weight = register_parameter("weight", torch::ones({k, 1, features}));
  bias = register_parameter("bias", torch::zeros({k, 1, features}));
}

torch::Tensor StackedLayerNormImpl::forward(const torch::Tensor& x) {
  return torch::layer_norm(x, {x.size(-1)}) * weight + bias;
}

StackedConv1dImpl::StackedConv1dImpl(int64_t k_, int64_t in, int64_t out, int64_t kernel,
                                     int64_t stride_, int64_t padding_)
    : k(k_), stride(stride_), padding(padding_) {
  weight = register_parameter("weight", uniform_init({k, out, in, kernel}, in * kernel));
  bias = register_parameter("bias", uniform_init({k, out}, in * kernel));
}

torch::Tensor StackedConv1dImpl::forward(const torch::Tensor& x) {
  return torch::conv1d(x, weight.flatten(0, 1), bias.flatten(), stride, padding, 1, k);
}

StackedConvTranspose1dImpl::StackedConvTranspose1dImpl(int64_t k_, int64_t in, int64_t out,
                                                       int64_t kernel, int64_t stride_,
                                                       int64_t padding_)
    : k(k_), stride(stride_), padding(padding_) {
  // PyTorch computes the transposed-conv fan-in from weight dim 1 (out/groups) * kernel.
  weight = register_parameter("weight", uniform_init({k, in, out, kernel}, out * kernel));
  bias = register_parameter("bias", uniform_init({k, out}, out * kernel));
}

torch::Tensor StackedConvTranspose1dImpl::forward(const torch::Tensor& x) {
  return torch::conv_transpose1d(x, weight.flatten(0, 1), bias.flatten(), stride, padding, 0, k);
}

StackedGroupNormImpl::StackedGroupNormImpl(int64_t k_, int64_t groups_, int64_t channels)
    : k(k_), groups(groups_) {
  weight = register_parameter("weight", torch::ones({k, channels}));
  bias = register_parameter("bias", torch::zeros({k, channels}));
}

torch::Tensor StackedGroupNormImpl::forward(const torch::Tensor& x) {
  return torch::group_norm(x, k * groups, weight.flatten(), bias.flatten());
}

bool kernels_apply() { return kernels_enabled() && !torch::GradMode::is_enabled(); }

const float* float_data(const torch::Tensor& t) {
  FDP_ASSERT(t.is_contiguous() && t.scalar_type() == torch::kFloat32,
             "kernel operand must be contiguous float32, got {} ({}contiguous)",
             std::string(t.dtype().name()), t.is_contiguous() ? "" : "non-");
  return t.data_ptr<float>();
}

const float* row_data(const torch::Tensor& stacked, int64_t k) {
  FDP_ASSERT(k >= 0 && k < stacked.size(0), "row {} of a stack of {}", k, stacked.size(0));
  return float_data(stacked) + k * (stacked.numel() / stacked.size(0));
}

torch::Tensor split_components(const torch::Tensor& x, int64_t k) {
  return x.view({x.size(0), k, x.size(1) / k, x.size(2)});
}

torch::Tensor merge_components(const torch::Tensor& x) {
  return x.reshape({x.size(0), x.size(1) * x.size(2), x.size(3)});
}

}  // namespace fdp::policy::nn
