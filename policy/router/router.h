#pragma once
// The router: Linear(cond_dim, hidden) -> Mish -> Linear(hidden, K) on the conditioning
// vector, giving one weight per component. Computed once per action request.
//   softmax: w = softmax(logits)                       (non-negative, sums to 1; default)
//   raw:     w = logits / (softplus(T) + 0.01)         (learned scalar T, authors' code)
#include <torch/torch.h>

#include "fdp/policy_config.pb.h"

namespace fdp::policy {

class RouterImpl : public torch::nn::Module {
 public:
  RouterImpl(const pb::RouterConfig& config, int64_t cond_dim, int64_t k);
  torch::Tensor forward(const torch::Tensor& cond);  // [B, C] -> [B, K]
  int64_t size() const { return k_; }
  bool softmax_mode() const { return config_.mode() == pb::RouterConfig::SOFTMAX; }

  // A router with one more output. Old rows are copied; the new output row is the mean of the
  // old rows plus uniform noise in [0, noise) (upcycling), its bias zero.
  std::shared_ptr<RouterImpl> grown(double noise, torch::Generator& gen) const;

  torch::nn::Linear fc1{nullptr}, fc2{nullptr};
  torch::Tensor temperature;  // raw mode only

 private:
  pb::RouterConfig config_;
  int64_t cond_dim_, k_;
};
TORCH_MODULE(Router);

// The batch estimate of the mutual information between a sample and the component it is
// routed to, for softmax weights w [B, K]: H(mean_b w_b) - mean_b H(w_b), in nats. 0 when every
// sample gets the same weights; ln K when each gets one component and all are used equally.
// Training subtracts train.router_specialisation times it from the loss.
torch::Tensor routing_information(const torch::Tensor& weights);

// The number of components a router module's tensors (as checkpoints and parameter streaming
// name them) weigh, or -1 when they hold no "fc2.bias".
int64_t router_outputs(const std::vector<std::pair<std::string, torch::Tensor>>& tensors);

}  // namespace fdp::policy
