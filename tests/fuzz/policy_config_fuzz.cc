// A policy config as a user or a graph file hands it over (text format): parse_config parses
// and validates it; anything but a named fdp::Error is a finding.
#include <google/protobuf/text_format.h>

#include "common/error.h"
#include "fdp/policy_config.pb.h"
#include "policy/config.h"
#include "tests/fuzz/fuzz_target.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  try {
    fdp::policy::parse_config(std::string(reinterpret_cast<const char*>(data), size), "fuzz input");
  } catch (const fdp::Error&) {
    // Malformed or invalid: refused with a named error.
  }
  return 0;
}

namespace fdp::fuzz {
std::vector<std::string> seeds() {
  std::string text;
  google::protobuf::TextFormat::PrintToString(policy::default_low_dim_config(39, 4, 4), &text);
  auto unet = policy::default_low_dim_config(39, 4, 2);
  for (auto& c : *unet.mutable_components()) {
    c.clear_mlp();
    c.mutable_unet1d()->add_down_dims(64);
    c.mutable_unet1d()->add_down_dims(128);
  }
  std::string unet_text;
  google::protobuf::TextFormat::PrintToString(unet, &unet_text);
  return {text, unet_text};
}
}  // namespace fdp::fuzz
