#include "policy/model.h"

#include "common/error.h"

namespace fdp::policy {
namespace {

NamedTensors named(const torch::nn::Module& m) {
  NamedTensors out;
  for (const auto& p : m.named_parameters(true)) out.emplace_back(p.key(), p.value());
  return out;
}

}  // namespace

int64_t component_of_module(const std::string& name) {
  static const std::string prefix = "component.";
  if (name.rfind(prefix, 0) != 0) return -1;
  try {
    return std::stoll(name.substr(prefix.size()));
  } catch (...) {
    return -1;
  }
}

std::string component_module(int64_t index) { return "component." + std::to_string(index); }

PolicyModel::PolicyModel(const pb::PolicyConfig& config) : config_(config) {
  const int64_t k = config.components_size();
  if (k < 1) fail("policy config: needs at least one component, got {}", k);
  encoder_ = ObservationEncoder(config.encoder(), config.obs_dim(), config.n_obs_steps());
  shape_ = {config.horizon(), config.action_dim(), encoder_->output_dim()};
  router_ = Router(config.router(), shape_.cond_dim, k);
  // Group components by identical architecture, in order of first appearance.
  std::vector<std::string> keys;
  std::vector<std::vector<int64_t>> members;
  for (int64_t i = 0; i < k; ++i) {
    std::string key;
    config.components(i).SerializeToString(&key);
    auto it = std::find(keys.begin(), keys.end(), key);
    if (it == keys.end()) {
      keys.push_back(key);
      members.push_back({i});
    } else {
      members[it - keys.begin()].push_back(i);
    }
  }
  slots_.resize(k);
  for (size_t g = 0; g < members.size(); ++g) {
    Group group;
    group.members = members[g];
    group.stack = make_component_stack(config.components(members[g][0]), shape_,
                                       static_cast<int64_t>(members[g].size()));
    for (size_t r = 0; r < members[g].size(); ++r) {
      slots_[members[g][r]] = {static_cast<int64_t>(g), static_cast<int64_t>(r)};
    }
    groups_.push_back(group);
  }
  normaliser_ = {AffineNormaliser::identity(config.obs_dim()),
                 AffineNormaliser::identity(config.action_dim())};
}

PolicyModel::Slot PolicyModel::slot(int64_t component) const {
  if (component < 0 || component >= num_components()) {
    fail("component {} does not exist (policy has {})", component, num_components());
  }
  return slots_[component];
}

torch::Tensor PolicyModel::encode(const Observation& obs) {
  if (!obs.low_dim.defined()) fail("observation: low_dim state missing");
  return encoder_->forward(normaliser_.obs.normalise(obs.low_dim), obs.image, obs.task_id);
}

torch::Tensor PolicyModel::eval_components(const torch::Tensor& x, const torch::Tensor& timesteps,
                                           const torch::Tensor& cond) {
  if (groups_.size() == 1) return groups_[0].stack->forward(x, timesteps, cond);
  std::vector<torch::Tensor> rows(num_components());
  for (auto& g : groups_) {
    auto eps = g.stack->forward(x, timesteps, cond);
    for (size_t r = 0; r < g.members.size(); ++r) rows[g.members[r]] = eps[r];
  }
  return torch::stack(rows);
}

std::vector<std::string> PolicyModel::module_names() const {
  std::vector<std::string> out = {"encoder", "router"};
  for (int64_t i = 0; i < num_components(); ++i) out.push_back(component_module(i));
  return out;
}

NamedTensors PolicyModel::module_parameters(const std::string& name) const {
  if (name == "encoder") return named(*encoder_);
  if (name == "router") return named(*router_);
  const int64_t c = component_of_module(name);
  if (c < 0) fail("unknown module '{}'", name);
  auto s = slot(c);
  return groups_[s.group].stack->row_parameters(s.row);
}

void PolicyModel::load_module(const std::string& name, const NamedTensors& params,
                              const std::string& origin) {
  const int64_t c = component_of_module(name);
  if (c >= 0) {
    auto s = slot(c);
    groups_[s.group].stack->load_row(s.row, params, origin);
    return;
  }
  copy_named(module_parameters(name), params, origin);
}

void PolicyModel::copy_from(const PolicyModel& other) {
  for (const auto& name : module_names()) load_module(name, other.module_parameters(name), name);
  normaliser_ = other.normaliser_.clone();
}

void PolicyModel::train(bool on) {
  encoder_->train(on);
  router_->train(on);
  for (auto& g : groups_) g.stack->train(on);
}

void PolicyModel::set_router(Router router) { router_ = std::move(router); }

int64_t PolicyModel::parameter_count() const {
  int64_t n = 0;
  for (const auto& name : module_names()) {
    for (const auto& [_, t] : module_parameters(name)) n += t.numel();
  }
  return n;
}

}  // namespace fdp::policy
