// A streamed or stored module's bytes, as a hostile learner or a damaged file could hold them:
// decode_module, then the load a receiver does (names and shapes checked before anything is
// copied) into a small policy's modules. Everything but a named fdp::Error is a finding.
#include "common/error.h"
#include "policy/checkpoint.h"
#include "policy/config.h"
#include "policy/model.h"
#include "tests/fuzz/fuzz_target.h"

namespace {

fdp::policy::PolicyModel& model() {
  static fdp::policy::PolicyModel m([] {
    auto c = fdp::policy::default_low_dim_config(5, 2, 2);
    for (auto& comp : *c.mutable_components()) comp.mutable_mlp()->set_width(8);
    return c;
  }());
  return m;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string bytes(reinterpret_cast<const char*>(data), size);
  try {
    auto mod = fdp::policy::checkpoint::decode_module(bytes, "fuzz input");
    // The receivers load by the name the module carries, as streaming does.
    torch::NoGradGuard no_grad;
    for (const auto& name : model().module_names()) {
      if (name == mod.name) model().load_module(name, mod.tensors, "fuzz input");
    }
  } catch (const fdp::Error&) {
    // Refused with a named error: what hostile bytes should get.
  }
  return 0;
}

namespace fdp::fuzz {
std::vector<std::string> seeds() {
  // Every module of the small policy, as streaming sends them.
  std::vector<std::string> out;
  for (const auto& name : model().module_names()) {
    policy::checkpoint::Module m;
    m.name = name;
    m.tensors = model().module_parameters(name);
    out.push_back(policy::checkpoint::encode_module(m));
  }
  return out;
}
}  // namespace fdp::fuzz
