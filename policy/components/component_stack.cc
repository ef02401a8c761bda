#include "policy/components/component_stack.h"

#include <algorithm>

#include "common/error.h"
#include "common/hash.h"
#include "policy/components/mlp_stack.h"
#include "policy/components/moe_mlp_stack.h"
#include "policy/components/unet1d_stack.h"
#include "policy/format.h"
#include "policy/nn/stacked_layers.h"

namespace fdp::policy {

torch::Tensor ComponentStack::forward_prepared(const torch::Tensor& x, int64_t timestep,
                                               const torch::Tensor& cond, RequestCache* cache) {
  return select_rows(forward(x, torch::full({x.size(0)}, timestep, torch::kInt64), cond), cache);
}

torch::Tensor ComponentStack::forward_prepared_rows(const torch::Tensor& x,
                                                    const std::vector<int64_t>& timesteps,
                                                    const torch::Tensor& cond,
                                                    RequestCache* cache) {
  FDP_ASSERT(static_cast<int64_t>(timesteps.size()) == x.size(0), "{} timesteps for {} rows",
             timesteps.size(), x.size(0));
  if (std::all_of(timesteps.begin(), timesteps.end(),
                  [&](int64_t t) { return t == timesteps[0]; })) {
    return forward_prepared(x, timesteps[0], cond, cache);
  }
  return select_rows(forward(x, torch::tensor(timesteps, torch::kInt64), cond), cache);
}

std::unique_ptr<RequestCache> ComponentStack::prepare_rows(const torch::Tensor& cond,
                                                           std::vector<int64_t> rows) {
  for (auto r : rows) FDP_ASSERT(r >= 0 && r < k_, "row {} of a stack of {}", r, k_);
  auto cache = prepare(cond);
  if (!cache) cache = std::make_unique<RequestCache>();
  cache->rows = std::move(rows);
  return cache;
}

bool ComponentStack::kernels_take(const torch::Tensor& x) {
  return nn::kernels_apply() && x.size(0) <= nn::kSmallGemmMaxRows &&
         x.scalar_type() == torch::kFloat32;
}

std::vector<int64_t> ComponentStack::rows_to_evaluate(const RequestCache* cache) const {
  if (cache && !cache->rows.empty()) return cache->rows;
  std::vector<int64_t> all(k_);
  for (int64_t k = 0; k < k_; ++k) all[k] = k;
  return all;
}

torch::Tensor ComponentStack::select_rows(const torch::Tensor& eps, const RequestCache* cache) {
  if (!cache || cache->rows.empty()) return eps;
  return eps.index_select(0, torch::tensor(cache->rows, torch::kInt64));
}

std::shared_ptr<ComponentStack> ComponentStack::select(const std::vector<int64_t>& rows) const {
  auto out = make_component_stack(config_, shape_, static_cast<int64_t>(rows.size()));
  torch::NoGradGuard no_grad;
  auto index = torch::tensor(rows, torch::kInt64);
  auto src = named_parameters(true);
  for (auto& dst : out->named_parameters(true)) {
    dst.value().copy_(src[dst.key()].index_select(0, index));
  }
  out->train(is_training());
  return out;
}

NamedTensors ComponentStack::row_parameters(int64_t row) const {
  FDP_ASSERT(row >= 0 && row < k_, "row {} of a stack of {}", row, k_);
  NamedTensors out;
  for (const auto& p : named_parameters(true)) out.emplace_back(p.key(), p.value()[row]);
  return out;
}

void ComponentStack::load_row(int64_t row, const NamedTensors& params, const std::string& origin) {
  copy_named(row_parameters(row), params, origin + " (" + architecture_name(config_) + ")");
}

int64_t ComponentStack::parameter_version() const {
  std::call_once(parameter_list_once_, [this] { parameter_list_ = parameters(true); });
  int64_t v = 0;
  for (const auto& p : parameter_list_) v += static_cast<int64_t>(p._version());
  return v;
}

bool ComponentStack::weights_moved() {
  const int64_t version = parameter_version();
  if (version == derived_version_) return false;
  derived_version_ = version;
  return true;
}

int64_t ComponentStack::row_numel() const {
  int64_t n = 0;
  for (const auto& p : parameters(true)) n += p.numel() / k_;
  return n;
}

std::shared_ptr<ComponentStack> make_component_stack(const pb::ComponentConfig& config,
                                                     const ComponentShape& shape, int64_t k) {
  switch (config.arch_case()) {
    case pb::ComponentConfig::kMlp:
      return std::make_shared<MlpStack>(config, shape, k);
    case pb::ComponentConfig::kUnet1D:
      return std::make_shared<Unet1dStack>(config, shape, k);
    case pb::ComponentConfig::kMoeMlp:
      return std::make_shared<MoeMlpStack>(config, shape, k);
    default:
      fail("component config has no architecture (expected mlp, unet1d or moe_mlp {{...}})");
  }
}

uint64_t architecture_hash(const pb::ComponentConfig& config, const ComponentShape& shape) {
  std::string bytes;
  config.SerializeToString(&bytes);
  bytes += "|" + std::to_string(shape.horizon) + "|" + std::to_string(shape.action_dim) + "|" +
           std::to_string(shape.cond_dim);
  return fnv1a64(bytes);
}

std::string architecture_name(const pb::ComponentConfig& config) {
  if (config.has_mlp()) {
    return "mlp(w" + std::to_string(config.mlp().width()) + ",d" +
           std::to_string(config.mlp().depth()) + ")";
  }
  if (config.has_moe_mlp()) {
    const auto& m = config.moe_mlp();
    return "moe_mlp(w" + std::to_string(m.width()) + ",d" + std::to_string(m.depth()) + ",e" +
           std::to_string(m.experts()) + (m.top_k() > 0 ? ",top" + std::to_string(m.top_k()) : "") +
           ")";
  }
  if (config.has_unet1d()) {
    std::string dims;
    for (auto d : unet_down_dims(config.unet1d()))
      dims += (dims.empty() ? "" : ",") + std::to_string(d);
    return "unet1d(" + dims + ")";
  }
  return "unknown";
}

}  // namespace fdp::policy
