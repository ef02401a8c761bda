#include "policy/router/router.h"

#include "policy/nn/stacked_layers.h"

namespace fdp::policy {

RouterImpl::RouterImpl(const pb::RouterConfig& config, int64_t cond_dim, int64_t k)
    : config_(config), cond_dim_(cond_dim), k_(k) {
  fc1 = register_module("fc1", torch::nn::Linear(cond_dim, config.hidden()));
  fc2 = register_module("fc2", torch::nn::Linear(config.hidden(), k));
  if (!softmax_mode()) temperature = register_parameter("temperature", torch::ones({1}));
}

torch::Tensor RouterImpl::forward(const torch::Tensor& cond) {
  auto logits = fc2(nn::mish(fc1(cond)));
  if (softmax_mode()) return torch::softmax(logits, -1);
  return logits / (torch::softplus(temperature) + 0.01);
}

std::shared_ptr<RouterImpl> RouterImpl::grown(double noise, torch::Generator& gen) const {
  auto out = std::make_shared<RouterImpl>(config_, cond_dim_, k_ + 1);
  torch::NoGradGuard no_grad;
  out->fc1->weight.copy_(fc1->weight);
  out->fc1->bias.copy_(fc1->bias);
  auto w = fc2->weight;  // [K, hidden]
  auto extra = w.mean(0, true) + torch::rand({1, w.size(1)}, gen) * noise;
  out->fc2->weight.copy_(torch::cat({w, extra}, 0));
  out->fc2->bias.copy_(torch::cat({fc2->bias, torch::zeros({1})}, 0));
  if (temperature.defined()) out->temperature.copy_(temperature);
  return out;
}

torch::Tensor routing_information(const torch::Tensor& weights) {
  // 0 log 0 = 0: clamping inside the log leaves those terms at 0 and their gradient finite.
  auto entropy = [](const torch::Tensor& p) { return -(p * p.clamp_min(1e-12).log()).sum(-1); };
  return entropy(weights.mean(0)) - entropy(weights).mean();
}

int64_t router_outputs(const std::vector<std::pair<std::string, torch::Tensor>>& tensors) {
  for (const auto& [name, t] : tensors) {
    if (name == "fc2.bias" && t.dim() == 1) return t.size(0);
  }
  return -1;
}

}  // namespace fdp::policy
