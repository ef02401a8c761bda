#include "policy/components/moe_mlp_stack.h"

#include <limits>

#include "common/error.h"

namespace fdp::policy {

MoeMlpStack::MoeMlpStack(const pb::ComponentConfig& config, const ComponentShape& shape, int64_t k)
    : ComponentStack(config, shape, k) {
  const auto& c = config.moe_mlp();
  const int64_t w = c.width(), chunk = shape.horizon * shape.action_dim;
  if (w <= 0 || c.depth() <= 0 || c.step_embed_dim() < 4) {
    fail("moe_mlp component: width {}, depth {}, step_embed_dim {} must be positive (embed >= 4)",
         w, c.depth(), c.step_embed_dim());
  }
  if (c.experts() < 1 || c.experts() > 64 || c.top_k() < 0 || c.top_k() > c.experts()) {
    fail("moe_mlp component: experts {} must be in [1, 64] and top_k {} in [0, experts]",
         c.experts(), c.top_k());
  }
  step_dim_ = c.step_embed_dim();
  experts_ = c.experts();
  top_k_ = c.top_k() == 0 ? experts_ : c.top_k();
  const int64_t cond_dim = step_dim_ + shape.cond_dim;
  step1_ = register_module("step1", nn::StackedLinear(k, step_dim_, 4 * step_dim_));
  step2_ = register_module("step2", nn::StackedLinear(k, 4 * step_dim_, step_dim_));
  in_ = register_module("in", nn::StackedLinear(k, chunk, w));
  for (int i = 0; i < c.depth(); ++i) {
    Block b;
    const std::string p = "block" + std::to_string(i) + "_";
    b.norm = register_module(p + "norm", nn::StackedLayerNorm(k, w));
    b.film = register_module(p + "film", nn::StackedLinear(k, cond_dim, 2 * w));
    b.gate = register_module(p + "gate", nn::StackedLinear(k, cond_dim, experts_));
    b.fc1 = register_module(p + "fc1", nn::StackedExpertLinear(k, experts_, w, w));
    b.fc2 = register_module(p + "fc2", nn::StackedExpertLinear(k, experts_, w, w));
    blocks_.push_back(b);
  }
  out_norm_ = register_module("out_norm", nn::StackedLayerNorm(k, w));
  out_ = register_module("out", nn::StackedLinear(k, w, chunk));
}

// mish(cat(step embedding, c)) [K, B, S + C]: what FiLM and the gates read, as in MlpStack.
torch::Tensor MoeMlpStack::gate_input(const torch::Tensor& timesteps, const torch::Tensor& cond) {
  const int64_t b = cond.size(0);
  auto temb = nn::mish(nn::step_encoding(step1_, step2_, timesteps, step_dim_, k_));
  if (temb.size(1) != b) temb = temb.expand({k_, b, -1});  // one timestep for every row
  return torch::cat({temb, nn::mish(cond).unsqueeze(0).expand({k_, b, -1})}, -1);
}

torch::Tensor MoeMlpStack::gate(size_t block, const torch::Tensor& input) {
  auto logits = blocks_[block].gate(input);
  if (top_k_ < experts_) {
    // Ties at the k-th logit keep every tied expert: the mask never drops below k experts.
    auto kth = std::get<0>(logits.topk(top_k_, -1)).narrow(-1, top_k_ - 1, 1);
    logits = logits.masked_fill(logits < kth, -std::numeric_limits<float>::infinity());
  }
  return torch::softmax(logits, -1);
}

std::vector<torch::Tensor> MoeMlpStack::gates(const torch::Tensor& timesteps,
                                              const torch::Tensor& cond) {
  auto input = gate_input(timesteps, cond);
  std::vector<torch::Tensor> out;
  for (size_t i = 0; i < blocks_.size(); ++i) out.push_back(gate(i, input));
  return out;
}

torch::Tensor MoeMlpStack::forward(const torch::Tensor& x, const torch::Tensor& timesteps,
                                   const torch::Tensor& cond) {
  const int64_t b = x.size(0);
  auto f = gate_input(timesteps, cond);
  auto h = in_(x.reshape({1, b, -1}).expand({k_, b, -1}));
  for (size_t i = 0; i < blocks_.size(); ++i) {
    auto& blk = blocks_[i];
    auto film = blk.film(f).chunk(2, -1);                                      // [K, B, W] each
    auto g = gate(i, f).permute({0, 2, 1}).unsqueeze(-1);                      // [K, E, B, 1]
    auto y = blk.fc1(blk.norm(h).unsqueeze(1).expand({k_, experts_, b, -1}));  // [K, E, B, W]
    y = nn::mish(y * (1 + film[0].unsqueeze(1)) + film[1].unsqueeze(1));
    h = h + (blk.fc2(y) * g).sum(1);
  }
  return out_(nn::mish(out_norm_(h))).view({k_, b, shape_.horizon, shape_.action_dim});
}

}  // namespace fdp::policy
