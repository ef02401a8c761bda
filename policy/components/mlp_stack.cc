#include "policy/components/mlp_stack.h"

#include "common/error.h"

namespace fdp::policy {

MlpStack::MlpStack(const pb::ComponentConfig& config, const ComponentShape& shape, int64_t k)
    : ComponentStack(config, shape, k) {
  const auto& c = config.mlp();
  const int64_t w = c.width(), chunk = shape.horizon * shape.action_dim;
  if (w <= 0 || c.depth() <= 0 || c.step_embed_dim() < 4) {
    fail("mlp component: width {}, depth {}, step_embed_dim {} must be positive (embed >= 4)", w,
         c.depth(), c.step_embed_dim());
  }
  step_dim_ = c.step_embed_dim();
  width_ = w;
  const int64_t cond_dim = step_dim_ + shape.cond_dim;
  step1_ = register_module("step1", nn::StackedLinear(k, step_dim_, 4 * step_dim_));
  step2_ = register_module("step2", nn::StackedLinear(k, 4 * step_dim_, step_dim_));
  in_ = register_module("in", nn::StackedLinear(k, chunk, w));
  for (int i = 0; i < c.depth(); ++i) {
    Block b;
    const std::string p = "block" + std::to_string(i) + "_";
    b.norm = register_module(p + "norm", nn::StackedLayerNorm(k, w));
    b.film = register_module(p + "film", nn::StackedLinear(k, cond_dim, 2 * w));
    b.fc1 = register_module(p + "fc1", nn::StackedLinear(k, w, w));
    b.fc2 = register_module(p + "fc2", nn::StackedLinear(k, w, w));
    blocks_.push_back(b);
  }
  out_norm_ = register_module("out_norm", nn::StackedLayerNorm(k, w));
  out_ = register_module("out", nn::StackedLinear(k, w, chunk));
}

std::vector<torch::Tensor> MlpStack::step_terms(const torch::Tensor& timesteps) {
  auto temb = nn::mish(nn::step_encoding(step1_, step2_, timesteps, step_dim_, k_));
  std::vector<torch::Tensor> out;
  for (auto& blk : blocks_) out.push_back(blk.film->forward_rows(temb, 0, step_dim_, true));
  return out;
}

std::vector<torch::Tensor> MlpStack::cond_terms(const torch::Tensor& cond) {
  auto c = nn::mish(cond).unsqueeze(0).expand({k_, cond.size(0), -1});
  std::vector<torch::Tensor> out;
  for (auto& blk : blocks_)
    out.push_back(blk.film->forward_rows(c, step_dim_, shape_.cond_dim, false));
  return out;
}

torch::Tensor MlpStack::trunk(const torch::Tensor& x, const std::vector<torch::Tensor>& step,
                              const std::vector<torch::Tensor>& cond) {
  const int64_t b = x.size(0);
  auto h = in_(x.reshape({1, b, -1}).expand({k_, b, -1}));
  for (size_t i = 0; i < blocks_.size(); ++i) {
    auto& blk = blocks_[i];
    auto film = (step[i] + cond[i]).chunk(2, -1);
    auto y = blk.fc1(blk.norm(h));
    y = nn::mish(y * (1 + film[0]) + film[1]);
    h = h + blk.fc2(y);
  }
  return out_(nn::mish(out_norm_(h))).view({k_, b, shape_.horizon, shape_.action_dim});
}

torch::Tensor MlpStack::trunk_kernels(const torch::Tensor& x,
                                      const std::vector<const StepTerms*>& step,
                                      const std::vector<torch::Tensor>& cond,
                                      const std::vector<int64_t>& rows) {
  const int64_t b = x.size(0), w = width_, chunk = shape_.horizon * shape_.action_dim;
  auto xc = x.is_contiguous() ? x : x.contiguous();  // contiguous() dispatches even then
  auto out = torch::empty({static_cast<int64_t>(rows.size()), b, shape_.horizon, shape_.action_dim},
                          torch::kFloat32);
  thread_local std::vector<float> scratch;
  scratch.resize(static_cast<size_t>(3 * b * w));
  float *h = scratch.data(), *t = h + b * w, *y = t + b * w;
  if (packed_.empty()) {
    for (int64_t k = 0; k < k_; ++k) {
      auto pack = [&](const nn::StackedLinear& l) {
        packed_.push_back(
            nn::pack(nn::row_data(l->weight, k), l->weight.size(1), l->weight.size(2)));
      };
      pack(in_);
      for (auto& blk : blocks_) pack(blk.fc1), pack(blk.fc2);
      pack(out_);
    }
  }
  const size_t layers = 2 + 2 * blocks_.size();
  for (size_t n = 0; n < rows.size(); ++n) {
    const int64_t k = rows[n];
    // Row k of a stacked parameter [K, ...], and component k's packed matrices.
    auto row = [k](const torch::Tensor& p) { return nn::row_data(p, k); };
    const nn::PackedMatrix* mat = &packed_[k * layers];
    nn::packed_gemm(nn::float_data(xc), b, *mat++, row(in_->bias), h);
    for (size_t i = 0; i < blocks_.size(); ++i) {
      auto& blk = blocks_[i];
      for (int64_t r = 0; r < b; ++r)
        nn::layer_norm(h + r * w, row(blk.norm->weight), row(blk.norm->bias), t + r * w, w);
      nn::packed_gemm(t, b, *mat++, row(blk.fc1->bias), y);
      // FiLM: each row's step term is [K, 1, 2W] (its timestep), the c term [K, B, 2W].
      for (int64_t r = 0; r < b; ++r) {
        const float* s = row((*step[r])[i]);
        const float* c = row(cond[i]) + r * 2 * w;
        float* yr = y + r * w;
        for (int64_t o = 0; o < w; ++o) yr[o] = yr[o] * (1 + s[o] + c[o]) + s[w + o] + c[w + o];
      }
      nn::mish(y, y, b * w);
      nn::packed_gemm(y, b, *mat++, row(blk.fc2->bias), h, /*accumulate=*/true);
    }
    for (int64_t r = 0; r < b; ++r)
      nn::layer_norm(h + r * w, row(out_norm_->weight), row(out_norm_->bias), t + r * w, w);
    nn::mish(t, t, b * w);
    nn::packed_gemm(t, b, *mat, row(out_->bias), out.data_ptr<float>() + n * b * chunk);
  }
  return out;
}

torch::Tensor MlpStack::forward(const torch::Tensor& x, const torch::Tensor& timesteps,
                                const torch::Tensor& cond) {
  return trunk(x, step_terms(timesteps), cond_terms(cond));
}

namespace {
struct MlpRequestCache : RequestCache {
  std::vector<torch::Tensor> cond;
};
}  // namespace

std::unique_ptr<RequestCache> MlpStack::prepare(const torch::Tensor& cond) {
  auto cache = std::make_unique<MlpRequestCache>();
  cache->cond = cond_terms(cond);
  return cache;
}

void MlpStack::drop_stale() {
  if (weights_moved()) {
    step_cache_.clear();
    packed_.clear();
  }
}

const MlpStack::StepTerms& MlpStack::step_terms_at(int64_t timestep) {
  auto it = step_cache_.find(timestep);
  if (it == step_cache_.end()) {
    it = step_cache_.emplace(timestep, step_terms(torch::full({1}, timestep, torch::kInt64))).first;
  }
  return it->second;
}

torch::Tensor MlpStack::forward_prepared(const torch::Tensor& x, int64_t timestep,
                                         const torch::Tensor& cond, RequestCache* cache) {
  auto* c = dynamic_cast<MlpRequestCache*>(cache);
  if (!c) return ComponentStack::forward_prepared(x, timestep, cond, cache);
  drop_stale();
  const auto& step = step_terms_at(timestep);
  if (kernels_take(x)) {
    return trunk_kernels(x, std::vector<const StepTerms*>(x.size(0), &step), c->cond,
                         rows_to_evaluate(c));
  }
  return select_rows(trunk(x, step, c->cond), c);
}

torch::Tensor MlpStack::forward_prepared_rows(const torch::Tensor& x,
                                              const std::vector<int64_t>& timesteps,
                                              const torch::Tensor& cond, RequestCache* cache) {
  auto* c = dynamic_cast<MlpRequestCache*>(cache);
  if (!c || !kernels_take(x))
    return ComponentStack::forward_prepared_rows(x, timesteps, cond, cache);
  FDP_ASSERT(static_cast<int64_t>(timesteps.size()) == x.size(0), "{} timesteps for {} rows",
             timesteps.size(), x.size(0));
  drop_stale();
  std::vector<const StepTerms*> step;
  for (auto t : timesteps) step.push_back(&step_terms_at(t));  // map nodes do not move
  return trunk_kernels(x, step, c->cond, rows_to_evaluate(c));
}

}  // namespace fdp::policy
