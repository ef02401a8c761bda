#pragma once
// One component of a checkpoint loaded alone: what an actor process serves. Reads only the
// header and the module "component.<i>" (inference weights), never the other components.
#include <cstdint>
#include <memory>
#include <string>

#include "fdp/policy_config.pb.h"
#include "policy/components/component_stack.h"

namespace fdp::policy {

struct SingleComponent {
  int64_t index = 0;
  pb::PolicyConfig policy;  // the whole policy's description (shapes, schedule)
  ComponentShape shape;
  uint64_t architecture_hash = 0;
  uint64_t parameter_version = 0;
  bool frozen = false;
  int64_t train_steps = 0;                // valid diffusion timesteps are [0, train_steps)
  std::shared_ptr<ComponentStack> stack;  // one row: the component's weights
};

SingleComponent load_component(const std::string& checkpoint_path, int64_t index);

// A component the checkpoint does not hold yet (new-component adaptation against a running
// graph): index >= K, with the architecture of component `source`. Its weights are a copy of
// the source's, a placeholder until the learner streams the first version; the config gets
// components K..index appended with that architecture. parameter_version is 0.
SingleComponent new_component(const std::string& checkpoint_path, int64_t index, int64_t source);

// The component shape (horizon, action dim, conditioning dim) a policy config implies.
ComponentShape component_shape(const pb::PolicyConfig& config);

}  // namespace fdp::policy
