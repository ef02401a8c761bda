#include "policy/components/unet1d_stack.h"

#include "common/error.h"

namespace fdp::policy {

std::vector<int64_t> unet_down_dims(const pb::Unet1dComponentConfig& config) {
  if (config.down_dims_size() == 0) return {256, 512, 1024};
  return {config.down_dims().begin(), config.down_dims().end()};
}

Unet1dStack::Unet1dStack(const pb::ComponentConfig& config, const ComponentShape& shape, int64_t k)
    : ComponentStack(config, shape, k) {
  const auto& c = config.unet1d();
  step_dim_ = c.step_embed_dim();
  kernel_ = c.kernel_size();
  groups_ = c.n_groups();
  const auto dims = unet_down_dims(c);
  const int64_t levels = static_cast<int64_t>(dims.size());
  if (shape.horizon % (int64_t{1} << (levels - 1)) != 0) {
    fail("unet1d component: horizon {} must be divisible by 2^{} for down_dims of length {}",
         shape.horizon, levels - 1, levels);
  }
  for (auto d : dims) {
    if (d % groups_ != 0)
      fail("unet1d component: down_dim {} not divisible by n_groups {}", d, groups_);
  }
  if (kernel_ % 2 == 0) fail("unet1d component: kernel_size {} must be odd", kernel_);

  step1_ = register_module("step1", nn::StackedLinear(k, step_dim_, 4 * step_dim_));
  step2_ = register_module("step2", nn::StackedLinear(k, 4 * step_dim_, step_dim_));
  std::vector<int64_t> all = {shape.action_dim};
  all.insert(all.end(), dims.begin(), dims.end());
  for (int64_t i = 0; i < levels; ++i) {
    const std::string p = "down" + std::to_string(i) + "_";
    down_.emplace_back(make_res(p + "res0", all[i], all[i + 1]),
                       make_res(p + "res1", all[i + 1], all[i + 1]));
    downsample_.push_back(
        i + 1 < levels ? register_module(p + "downsample",
                                         nn::StackedConv1d(k, all[i + 1], all[i + 1], 3, 2, 1))
                       : nn::StackedConv1d(nullptr));
  }
  const int64_t mid = dims.back();
  mid_.push_back(make_res("mid0", mid, mid));
  mid_.push_back(make_res("mid1", mid, mid));
  // Up path over reversed (dim_in, dim_out) pairs of levels 1.., as in ConditionalUnet1D.
  for (int64_t i = levels - 1, j = 0; i >= 1; --i, ++j) {
    const int64_t dim_in = all[i], dim_out = all[i + 1];
    const std::string p = "up" + std::to_string(j) + "_";
    up_.emplace_back(make_res(p + "res0", dim_out * 2, dim_in),
                     make_res(p + "res1", dim_in, dim_in));
    // ConditionalUnet1D upsamples after every up level (its is_last test never fires).
    upsample_.push_back(
        register_module(p + "upsample", nn::StackedConvTranspose1d(k, dim_in, dim_in, 4, 2, 1)));
  }
  final_block_ = make_conv("final_block", dims.front(), dims.front());
  final_conv_ =
      register_module("final_conv", nn::StackedConv1d(k, dims.front(), shape.action_dim, 1));
}

Unet1dStack::ConvBlock Unet1dStack::make_conv(const std::string& name, int64_t in, int64_t out) {
  ConvBlock b;
  b.conv = register_module(name + "_conv", nn::StackedConv1d(k_, in, out, kernel_, 1, kernel_ / 2));
  b.norm = register_module(name + "_norm", nn::StackedGroupNorm(k_, groups_, out));
  return b;
}

Unet1dStack::ResBlock Unet1dStack::make_res(const std::string& name, int64_t in, int64_t out) {
  ResBlock r;
  r.block0 = make_conv(name + "_block0", in, out);
  r.block1 = make_conv(name + "_block1", out, out);
  r.film =
      register_module(name + "_film", nn::StackedLinear(k_, step_dim_ + shape_.cond_dim, 2 * out));
  if (in != out)
    r.residual = register_module(name + "_residual", nn::StackedConv1d(k_, in, out, 1));
  r.out_channels = out;
  return r;
}

torch::Tensor Unet1dStack::run_res(ResBlock& r, const torch::Tensor& x,
                                   const torch::Tensor& global) {
  const int64_t b = x.size(0), c = r.out_channels;
  auto out = r.block0(x);
  // FiLM: [K, B, 2C] -> scale, bias as [B, K*C, 1].
  auto film = r.film(global).view({k_, b, 2, c}).permute({1, 0, 2, 3});
  auto scale = film.select(2, 0).reshape({b, k_ * c, 1});
  auto bias = film.select(2, 1).reshape({b, k_ * c, 1});
  out = r.block1(scale * out + bias);
  return out + (r.residual ? r.residual(x) : x);
}

torch::Tensor Unet1dStack::forward(const torch::Tensor& x, const torch::Tensor& timesteps,
                                   const torch::Tensor& cond) {
  const int64_t b = x.size(0);
  auto temb = nn::sinusoidal_embedding(timesteps, step_dim_).unsqueeze(0).expand({k_, b, -1});
  temb = step2_(nn::mish(step1_(temb)));
  auto global = nn::mish(torch::cat({temb, cond.unsqueeze(0).expand({k_, b, -1})}, -1));

  auto h = x.transpose(1, 2).repeat({1, k_, 1});  // [B, K*A, H]
  std::vector<torch::Tensor> skips;
  for (size_t i = 0; i < down_.size(); ++i) {
    h = run_res(down_[i].first, h, global);
    h = run_res(down_[i].second, h, global);
    skips.push_back(h);
    if (downsample_[i]) h = downsample_[i](h);
  }
  for (auto& r : mid_) h = run_res(r, h, global);
  for (size_t j = 0; j < up_.size(); ++j) {
    h = nn::merge_components(torch::cat(
        {nn::split_components(h, k_), nn::split_components(skips[skips.size() - 1 - j], k_)}, 2));
    h = run_res(up_[j].first, h, global);
    h = run_res(up_[j].second, h, global);
    h = upsample_[j](h);
  }
  h = final_conv_(final_block_(h));  // [B, K*A, H]
  return h.view({b, k_, shape_.action_dim, shape_.horizon}).permute({1, 0, 3, 2}).contiguous();
}

}  // namespace fdp::policy
