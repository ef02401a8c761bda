#include "learner/sim_policy.h"

#include <chrono>

#include "common/error.h"

namespace fdp::learner {

InProcessPolicy::InProcessPolicy(std::shared_ptr<policy::Policy> policy, std::string name,
                                 policy::ActOptions options)
    : policy_(std::move(policy)), name_(std::move(name)), options_(std::move(options)) {
  if (policy_->config().obs_dim() != sim::kObsDim) {
    fail("policy {} observes {} values per step, the task suite provides {}", name_,
         policy_->config().obs_dim(), sim::kObsDim);
  }
  if (policy_->config().action_dim() != sim::kActionDim) {
    fail("policy {} acts in {} dimensions, the task suite takes {}", name_,
         policy_->config().action_dim(), sim::kActionDim);
  }
}

void InProcessPolicy::reset(const sim::Task&, uint64_t seed) {
  seed_ = seed;
  calls_ = 0;
}

std::vector<sim::Action> InProcessPolicy::act(const std::vector<const sim::Observation*>& history) {
  const int64_t to = static_cast<int64_t>(history.size());
  policy::Observation obs;
  obs.low_dim = torch::empty({1, to, sim::kObsDim});
  for (int64_t t = 0; t < to; ++t) {
    for (int64_t d = 0; d < sim::kObsDim; ++d)
      obs.low_dim[0][t][d] = static_cast<float>(history[t]->low_dim[d]);
  }
  if (policy_->config().encoder().low_dim().num_tasks() > 0) {
    obs.task_id = torch::full({1}, history.back()->task_id, torch::kInt64);
  }
  const auto t0 = std::chrono::steady_clock::now();
  auto r = policy_->act(obs, sim::action_request_seed(seed_, calls_++), options_);
  if (on_latency)
    on_latency(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
  if (on_weights) {
    auto w = r.weights[0].to(torch::kDouble).contiguous();
    on_weights(history.back()->step,
               std::vector<double>(w.data_ptr<double>(), w.data_ptr<double>() + w.numel()));
  }
  auto exec = r.executed[0];
  std::vector<sim::Action> out(exec.size(0));
  for (int64_t i = 0; i < exec.size(0); ++i) {
    for (int64_t d = 0; d < sim::kActionDim; ++d) out[i][d] = exec[i][d].item<double>();
  }
  if (on_act) on_act(*history.back(), out);
  return out;
}

}  // namespace fdp::learner
