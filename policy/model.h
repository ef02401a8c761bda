#pragma once
// PolicyModel: the parameters of one FDP (the immutable description is its PolicyConfig):
// observation encoder, router, and the K components grouped into stacks by architecture so
// same-architecture components run as one batched computation. No optimiser state, no
// per-request scratch.
#include <torch/torch.h>

#include <memory>
#include <string>
#include <vector>

#include "fdp/policy_config.pb.h"
#include "policy/components/component_stack.h"
#include "policy/encoder/observation_encoder.h"
#include "policy/named_tensors.h"
#include "policy/normaliser.h"
#include "policy/router/router.h"

namespace fdp::policy {

class PolicyModel {
 public:
  explicit PolicyModel(const pb::PolicyConfig& config);

  struct Group {
    std::shared_ptr<ComponentStack> stack;
    std::vector<int64_t> members;  // global component index of each row
  };
  struct Slot {
    int64_t group, row;
  };

  const pb::PolicyConfig& config() const { return config_; }
  int64_t num_components() const { return static_cast<int64_t>(slots_.size()); }
  const ComponentShape& shape() const { return shape_; }
  const std::vector<Group>& groups() const { return groups_; }
  Slot slot(int64_t component) const;

  ObservationEncoder& encoder() { return encoder_; }
  Router& router() { return router_; }
  Normaliser& normaliser() { return normaliser_; }
  const Normaliser& normaliser() const { return normaliser_; }

  // Observation -> conditioning c [B, C] (normalises the low-dim state).
  torch::Tensor encode(const Observation& obs);

  // All components: [K, B, H, A] in global order.
  torch::Tensor eval_components(const torch::Tensor& x, const torch::Tensor& timesteps,
                                const torch::Tensor& cond);

  // Named modules, as checkpoints and parameter streaming see them: "encoder", "router",
  // "component.<i>". Tensors are views of the live parameters.
  std::vector<std::string> module_names() const;
  std::vector<std::pair<std::string, torch::Tensor>> module_parameters(
      const std::string& name) const;
  void load_module(const std::string& name, const NamedTensors& params, const std::string& origin);

  // Copies every parameter and the normaliser of `other` (same config).
  void copy_from(const PolicyModel& other);
  void train(bool on);

  // Replaces the router (adaptation grows it by one output).
  void set_router(Router router);
  int64_t parameter_count() const;

 private:
  pb::PolicyConfig config_;
  ComponentShape shape_;
  ObservationEncoder encoder_{nullptr};
  Router router_{nullptr};
  std::vector<Group> groups_;
  std::vector<Slot> slots_;
  Normaliser normaliser_;
};

// "component.3" -> 3, or -1 if `name` is not a component module.
int64_t component_of_module(const std::string& name);
std::string component_module(int64_t index);

}  // namespace fdp::policy
