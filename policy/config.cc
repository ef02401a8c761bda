#include "policy/config.h"

#include <google/protobuf/io/tokenizer.h>
#include <google/protobuf/text_format.h>

#include <cmath>
#include <fstream>
#include <sstream>

#include "common/error.h"

namespace fdp::policy {
namespace {

class Collector : public google::protobuf::io::ErrorCollector {
 public:
  void AddError(int line, int column, const std::string& message) override {
    if (first.empty()) first = fmt::format("line {}, column {}: {}", line + 1, column + 1, message);
  }
  std::string first;
};

}  // namespace

pb::PolicyConfig parse_config(const std::string& text, const std::string& origin) {
  pb::PolicyConfig config;
  Collector errors;
  google::protobuf::TextFormat::Parser parser;
  parser.RecordErrorsTo(&errors);
  if (!parser.ParseFromString(text, &config)) fail("config {}: {}", origin, errors.first);
  validate(config);
  return config;
}

pb::PolicyConfig load_config(const std::string& path) {
  std::ifstream in(path);
  if (!in) fail("config {}: cannot open", path);
  std::stringstream ss;
  ss << in.rdbuf();
  return parse_config(ss.str(), path);
}

pb::PolicyConfig default_low_dim_config(int64_t obs_dim, int64_t action_dim, int64_t k) {
  pb::PolicyConfig c;
  c.set_obs_dim(obs_dim);
  c.set_action_dim(action_dim);
  c.mutable_encoder()->mutable_low_dim();
  c.mutable_router();
  c.mutable_scheduler();
  c.mutable_normaliser();
  c.mutable_train()->mutable_optimizer();
  c.mutable_train()->mutable_ema();
  for (int64_t i = 0; i < k; ++i) c.add_components()->mutable_mlp();
  validate(c);
  return c;
}

void validate(const pb::PolicyConfig& c) {
  if (c.obs_dim() <= 0) fail("config: obs_dim must be > 0, got {}", c.obs_dim());
  if (c.action_dim() <= 0) fail("config: action_dim must be > 0, got {}", c.action_dim());
  if (c.horizon() <= 0) fail("config: horizon must be > 0, got {}", c.horizon());
  if (c.n_obs_steps() <= 0) fail("config: n_obs_steps must be > 0, got {}", c.n_obs_steps());
  if (c.n_action_steps() <= 0 || c.n_obs_steps() - 1 + c.n_action_steps() > c.horizon()) {
    fail("config: n_obs_steps - 1 + n_action_steps = {} must be in [1, horizon {}]",
         c.n_obs_steps() - 1 + c.n_action_steps(), c.horizon());
  }
  if (c.components_size() == 0) fail("config: at least one component required");
  for (int i = 0; i < c.components_size(); ++i) {
    if (c.components(i).arch_case() == pb::ComponentConfig::ARCH_NOT_SET) {
      fail("config: components[{}] names no architecture (mlp {{}}, unet1d {{}} or moe_mlp {{}})",
           i);
    }
  }
  const auto& s = c.scheduler();
  if (s.inference_steps() < 1 || s.inference_steps() > s.train_steps()) {
    fail("config: scheduler.inference_steps {} must be in [1, train_steps {}]", s.inference_steps(),
         s.train_steps());
  }
  if (c.train().component_dropout() < 0 || c.train().component_dropout() >= 1) {
    fail("config: train.component_dropout {} must be in [0, 1)", c.train().component_dropout());
  }
  const double spec = c.train().router_specialisation();
  if (!std::isfinite(spec) || spec < 0 || spec > 100) {
    fail("config: train.router_specialisation {} must be in [0, 100]", spec);
  }
  if (spec > 0 && (c.components_size() < 2 || c.router().mode() != pb::RouterConfig::SOFTMAX)) {
    fail(
        "config: train.router_specialisation {} needs a softmax router over >= 2 components "
        "(K = {})",
        spec, c.components_size());
  }
  if (c.router().hidden() <= 0)
    fail("config: router.hidden must be > 0, got {}", c.router().hidden());
}

}  // namespace fdp::policy
