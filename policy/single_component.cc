#include "policy/single_component.h"

#include "common/error.h"
#include "policy/checkpoint.h"
#include "policy/config.h"
#include "policy/encoder/observation_encoder.h"
#include "policy/model.h"

namespace fdp::policy {

ComponentShape component_shape(const pb::PolicyConfig& config) {
  // The conditioning width is the encoder's output width; building the (small) encoder is the
  // one place that knows it.
  ObservationEncoder encoder(config.encoder(), config.obs_dim(), config.n_obs_steps());
  return {config.horizon(), config.action_dim(), encoder->output_dim()};
}

namespace {
checkpoint::Contents read_validated(const std::string& path, const std::string& module) {
  auto contents = checkpoint::read(path, {module});
  try {
    validate(contents.header.config());
  } catch (const InputError& e) {
    fail("checkpoint {}: {}", path, e.what());
  }
  return contents;
}
}  // namespace

SingleComponent load_component(const std::string& checkpoint_path, int64_t index) {
  const std::string module = component_module(index);
  auto contents = read_validated(checkpoint_path, module);
  const auto& config = contents.header.config();
  if (index < 0 || index >= config.components_size()) {
    fail("checkpoint {}: component {} requested, but the policy has {} components (0..{})",
         checkpoint_path, index, config.components_size(), config.components_size() - 1);
  }
  const auto& mod = contents.at(module);
  SingleComponent c;
  c.index = index;
  c.policy = config;
  c.shape = component_shape(config);
  c.architecture_hash = architecture_hash(config.components(index), c.shape);
  if (mod.arch_hash != c.architecture_hash) {
    fail("checkpoint {}, module '{}': arch hash {:016x} does not match the config's {} ({:016x})",
         checkpoint_path, module, mod.arch_hash, architecture_name(config.components(index)),
         c.architecture_hash);
  }
  c.parameter_version = mod.param_version;
  c.frozen = mod.frozen;
  c.train_steps = config.scheduler().train_steps();
  c.stack = make_component_stack(config.components(index), c.shape, 1);
  c.stack->load_row(0, mod.tensors,
                    fmt::format("checkpoint {}, module '{}'", checkpoint_path, module));
  c.stack->eval();
  return c;
}

SingleComponent new_component(const std::string& checkpoint_path, int64_t index, int64_t source) {
  auto c = load_component(checkpoint_path, source);  // the architecture source, validated
  const int64_t k = c.policy.components_size();
  if (index < k) {
    fail("checkpoint {} already has component {} (K = {}); a new component needs index >= {}",
         checkpoint_path, index, k, k);
  }
  for (int64_t j = k; j <= index; ++j) *c.policy.add_components() = c.policy.components(source);
  c.index = index;
  c.parameter_version = 0;
  c.frozen = false;
  return c;
}

}  // namespace fdp::policy
