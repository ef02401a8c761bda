#include "policy/toy_task.h"

#include <ATen/CPUGeneratorImpl.h>

#include "policy/config.h"
#include "policy/model.h"

namespace fdp::policy::toy {

torch::Tensor mode_centres() {
  return torch::tensor({-0.5f, -0.5f, -0.5f, 0.5f, 0.5f, -0.5f, 0.5f, 0.5f}).view({4, 2});
}

torch::Tensor mode_probabilities(const torch::Tensor& o) {
  auto a = 0.5 * (1 - o), b = 0.5 * o;
  auto p = torch::stack({a, a, b, b}, 1);
  return 0.9 * p + 0.1 / kModes;
}

pb::PolicyConfig config(int64_t k, int64_t width, int64_t depth) {
  auto c = default_low_dim_config(1, 2, k);
  c.set_horizon(4);
  c.set_n_obs_steps(1);
  c.set_n_action_steps(4);
  for (auto& comp : *c.mutable_components()) {
    comp.mutable_mlp()->set_width(width);
    comp.mutable_mlp()->set_depth(depth);
    comp.mutable_mlp()->set_step_embed_dim(32);
  }
  c.mutable_router()->set_hidden(64);
  auto* opt = c.mutable_train()->mutable_optimizer();
  opt->set_lr(1e-3);
  opt->set_encoder_lr(1e-3);
  opt->set_warmup_steps(50);
  c.mutable_train()->set_batch_size(256);
  return c;
}

TrainBatch sample_batch(const pb::PolicyConfig& config, int64_t n, torch::Generator& gen) {
  auto o = torch::rand({n}, gen);
  auto modes = torch::multinomial(mode_probabilities(o), 1, true, gen).squeeze(1);
  auto centre = mode_centres().index_select(0, modes);  // [n, 2]
  auto actions = centre.unsqueeze(1).expand({n, config.horizon(), 2}) +
                 0.03 * torch::randn({n, config.horizon(), 2}, gen);
  TrainBatch b;
  b.obs.low_dim = o.view({n, 1, 1}).expand({n, config.n_obs_steps(), 1}).contiguous();
  b.actions = actions.contiguous();
  return b;
}

int64_t matched_width(int64_t k, int64_t width) {
  const auto target = PolicyModel(config(k, width)).parameter_count();
  int64_t w = width;
  while (PolicyModel(config(1, w + 8)).parameter_count() <= target) w += 8;
  return w;
}

void train(Policy& policy, int64_t steps, int64_t batch, uint64_t seed,
           const std::function<void(int64_t, double)>& on_step) {
  auto gen = at::make_generator<at::CPUGeneratorImpl>(seed);
  auto fit = sample_batch(policy.config(), 4096, gen);
  policy.fit_normaliser(fit.obs.low_dim.flatten(0, 1), fit.actions.flatten(0, 1));
  for (int64_t i = 0; i < steps; ++i) {
    const double loss = policy.train_step(sample_batch(policy.config(), batch, gen)).loss;
    if (on_step) on_step(i + 1, loss);
  }
}

Observation observation(double o, int64_t n, const pb::PolicyConfig& config) {
  Observation obs;
  obs.low_dim = torch::full({n, config.n_obs_steps(), 1}, o, torch::kFloat32);
  return obs;
}

torch::Tensor assign_modes(const torch::Tensor& actions) {
  auto mean = actions.mean(1);  // [N, 2]
  auto d = torch::cdist(mean, mode_centres());
  return d.argmin(1);
}

ModeFit evaluate(Policy& policy, double o, int64_t n, uint64_t seed, const ActOptions& options) {
  auto r = policy.act(observation(o, n, policy.config()), seed, options);
  auto counts = torch::bincount(assign_modes(r.actions), {}, kModes).to(torch::kFloat64) / n;
  auto expected = mode_probabilities(torch::tensor({o}, torch::kFloat32))[0].to(torch::kFloat64);
  ModeFit fit;
  for (int64_t j = 0; j < kModes; ++j) {
    fit.empirical.push_back(counts[j].item<double>());
    fit.expected.push_back(expected[j].item<double>());
    fit.total_variation += 0.5 * std::abs(fit.empirical.back() - fit.expected.back());
  }
  return fit;
}

}  // namespace fdp::policy::toy
