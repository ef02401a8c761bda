#include "policy/components/unet1d_stack.h"

#include "common/error.h"

#include <algorithm>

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
  auto temb = nn::step_encoding(step1_, step2_, timesteps, step_dim_, k_);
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

namespace {

struct UnetRequestCache : RequestCache {
  std::vector<torch::Tensor> cond;  // c term of each residual block's FiLM, [K, B, 2C]
};

using nn::float_data;
using nn::row_data;

// Component k of a stacked (transposed) convolution, packed.
template <typename Conv>
nn::PackedConv1d pack_conv(const Conv& conv, int64_t k, bool transposed) {
  const auto& w = conv->weight;  // [K, out, in, kernel], transposed [K, in, out, kernel]
  return nn::pack_conv1d(row_data(w, k), row_data(conv->bias, k),
                         transposed ? w.size(1) : w.size(2), transposed ? w.size(2) : w.size(1),
                         w.size(3), conv->stride, conv->padding, transposed);
}

}  // namespace

std::vector<Unet1dStack::ResBlock*> Unet1dStack::res_blocks() {
  std::vector<ResBlock*> out;
  for (auto& d : down_) out.push_back(&d.first), out.push_back(&d.second);
  for (auto& m : mid_) out.push_back(&m);
  for (auto& u : up_) out.push_back(&u.first), out.push_back(&u.second);
  return out;
}

std::unique_ptr<RequestCache> Unet1dStack::prepare(const torch::Tensor& cond) {
  auto cache = std::make_unique<UnetRequestCache>();
  auto c = nn::mish(cond).unsqueeze(0).expand({k_, cond.size(0), -1});
  for (auto* r : res_blocks())
    cache->cond.push_back(r->film->forward_rows(c, step_dim_, shape_.cond_dim, false).contiguous());
  return cache;
}

Unet1dStack::StepTerms Unet1dStack::step_terms(int64_t timestep) {
  // global = mish(cat(step embedding, c)): mish is elementwise, so each part is its own term.
  auto g = nn::mish(
      nn::step_encoding(step1_, step2_, torch::full({1}, timestep, torch::kInt64), step_dim_, k_));
  std::vector<torch::Tensor> out;
  for (auto* r : res_blocks())
    out.push_back(r->film->forward_rows(g, 0, step_dim_, true).contiguous());
  return out;
}

void Unet1dStack::pack_weights() {
  packed_res_.assign(k_, {});
  packed_down_.assign(k_, {});
  packed_up_.assign(k_, {});
  packed_final_block_.clear();
  packed_final_conv_.clear();
  for (int64_t k = 0; k < k_; ++k) {
    for (auto* r : res_blocks()) {
      PackedRes p{pack_conv(r->block0.conv, k, false), pack_conv(r->block1.conv, k, false), {}};
      if (r->residual) p.residual = pack_conv(r->residual, k, false);
      packed_res_[k].push_back(std::move(p));
    }
    for (auto& d : downsample_)
      packed_down_[k].push_back(d ? pack_conv(d, k, false) : nn::PackedConv1d{});
    for (auto& u : upsample_) packed_up_[k].push_back(pack_conv(u, k, true));
    packed_final_block_.push_back(pack_conv(final_block_.conv, k, false));
    packed_final_conv_.push_back(pack_conv(final_conv_, k, false));
  }
}

torch::Tensor Unet1dStack::run_kernels(const torch::Tensor& x,
                                       const std::vector<const StepTerms*>& step,
                                       const std::vector<torch::Tensor>& cond,
                                       const std::vector<int64_t>& rows) {
  if (packed_res_.empty()) pack_weights();
  const int64_t batch = x.size(0), horizon = shape_.horizon, action = shape_.action_dim;
  auto xc = x.is_contiguous() ? x : x.contiguous();
  auto out =
      torch::empty({static_cast<int64_t>(rows.size()), batch, horizon, action}, torch::kFloat32);
  const auto blocks = res_blocks();
  // Activations are position-major, [len, channels], one sample of one component at a time.
  struct Act {
    std::vector<float> v;
    int64_t len = 0, channels = 0;
  };
  for (size_t n = 0; n < rows.size(); ++n) {
    const int64_t k = rows[n];
    for (int64_t b = 0; b < batch; ++b) {
      const float* xb = float_data(xc) + b * horizon * action;
      Act h{{xb, xb + horizon * action}, horizon, action};
      auto conv_block = [&](const nn::PackedConv1d& conv, const nn::StackedGroupNorm& norm,
                            const Act& in) {
        Act a{std::vector<float>(static_cast<size_t>(conv.out_len(in.len) * conv.out)),
              conv.out_len(in.len), conv.out};
        conv.apply(in.v.data(), in.len, a.v.data());
        nn::group_norm(a.v.data(), a.len, a.channels, groups_, row_data(norm->weight, k),
                       row_data(norm->bias, k), a.v.data());
        nn::mish(a.v.data(), a.v.data(), a.len * a.channels);
        return a;
      };
      size_t j = 0;
      auto res = [&](const Act& in) {
        const ResBlock& r = *blocks[j];
        const PackedRes& p = packed_res_[k][j];
        Act a = conv_block(p.conv0, r.block0.norm, in);
        const int64_t c = a.channels;
        const float* s = row_data((*step[b])[j], k);
        const float* f = row_data(cond[j], k) + b * 2 * c;
        for (int64_t l = 0; l < a.len; ++l) {
          for (int64_t ch = 0; ch < c; ++ch) {
            float& v = a.v[l * c + ch];
            v = (s[ch] + f[ch]) * v + (s[c + ch] + f[c + ch]);
          }
        }
        Act o = conv_block(p.conv1, r.block1.norm, a);
        if (p.residual.taps.empty()) {
          for (size_t i = 0; i < o.v.size(); ++i) o.v[i] += in.v[i];
        } else {
          std::vector<float> rv(o.v.size());
          p.residual.apply(in.v.data(), in.len, rv.data());
          for (size_t i = 0; i < o.v.size(); ++i) o.v[i] += rv[i];
        }
        ++j;
        return o;
      };
      auto resample = [](const nn::PackedConv1d& conv, const Act& in) {
        Act a{std::vector<float>(static_cast<size_t>(conv.out_len(in.len) * conv.out)),
              conv.out_len(in.len), conv.out};
        conv.apply(in.v.data(), in.len, a.v.data());
        return a;
      };
      std::vector<Act> skips;
      for (size_t i = 0; i < down_.size(); ++i) {
        h = res(h);
        h = res(h);
        skips.push_back(h);
        if (!packed_down_[k][i].taps.empty()) h = resample(packed_down_[k][i], h);
      }
      for (size_t m = 0; m < mid_.size(); ++m) h = res(h);
      for (size_t u = 0; u < up_.size(); ++u) {
        // Channels of h, then of the skip, at every position (torch::cat along channels).
        const Act& s = skips[skips.size() - 1 - u];
        Act cat{std::vector<float>(static_cast<size_t>(h.len * (h.channels + s.channels))), h.len,
                h.channels + s.channels};
        for (int64_t l = 0; l < h.len; ++l) {
          std::copy(h.v.begin() + l * h.channels, h.v.begin() + (l + 1) * h.channels,
                    cat.v.begin() + l * cat.channels);
          std::copy(s.v.begin() + l * s.channels, s.v.begin() + (l + 1) * s.channels,
                    cat.v.begin() + l * cat.channels + h.channels);
        }
        h = res(cat);
        h = res(h);
        h = resample(packed_up_[k][u], h);
      }
      h = conv_block(packed_final_block_[k], final_block_.norm, h);
      packed_final_conv_[k].apply(h.v.data(), h.len,
                                  out.data_ptr<float>() + (n * batch + b) * horizon * action);
    }
  }
  return out;
}

void Unet1dStack::drop_stale() {
  if (weights_moved()) {
    step_cache_.clear();
    packed_res_.clear();
  }
}

const Unet1dStack::StepTerms& Unet1dStack::step_terms_at(int64_t timestep) {
  auto it = step_cache_.find(timestep);
  if (it == step_cache_.end()) it = step_cache_.emplace(timestep, step_terms(timestep)).first;
  return it->second;
}

torch::Tensor Unet1dStack::forward_prepared(const torch::Tensor& x, int64_t timestep,
                                            const torch::Tensor& cond, RequestCache* cache) {
  auto* c = dynamic_cast<UnetRequestCache*>(cache);
  if (!c || !kernels_take(x)) return ComponentStack::forward_prepared(x, timestep, cond, cache);
  drop_stale();
  return run_kernels(x, std::vector<const StepTerms*>(x.size(0), &step_terms_at(timestep)), c->cond,
                     rows_to_evaluate(c));
}

torch::Tensor Unet1dStack::forward_prepared_rows(const torch::Tensor& x,
                                                 const std::vector<int64_t>& timesteps,
                                                 const torch::Tensor& cond, RequestCache* cache) {
  auto* c = dynamic_cast<UnetRequestCache*>(cache);
  if (!c || !kernels_take(x))
    return ComponentStack::forward_prepared_rows(x, timesteps, cond, cache);
  FDP_ASSERT(static_cast<int64_t>(timesteps.size()) == x.size(0), "{} timesteps for {} rows",
             timesteps.size(), x.size(0));
  drop_stale();
  std::vector<const StepTerms*> step;
  for (auto t : timesteps) step.push_back(&step_terms_at(t));  // map nodes do not move
  return run_kernels(x, step, c->cond, rows_to_evaluate(c));
}

}  // namespace fdp::policy
