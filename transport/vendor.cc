#include "transport/vendor.h"

#include <cstdlib>
#include <cstring>

#include "common/error.h"

namespace fdp::transport {

const char* to_string(Vendor vendor) {
  switch (vendor) {
    case Vendor::kFastDds:
      return "fastdds";
    case Vendor::kCycloneDds:
      return "cyclonedds";
  }
  return "?";
}

Vendor parse_vendor(std::string_view text, std::string_view where) {
  if (text == "fastdds" || text == "fast") return Vendor::kFastDds;
  if (text == "cyclonedds" || text == "cyclone") return Vendor::kCycloneDds;
  fail("{}: unknown DDS vendor '{}' (expected fastdds or cyclonedds)", where, text);
}

Vendor default_vendor() {
  const char* env = std::getenv("FDP_DDS");
  if (env && *env) return parse_vendor(env, "FDP_DDS");
  return Vendor::kFastDds;
}

Vendor resolve_vendor(const std::optional<std::string>& flag_value) {
  if (flag_value && !flag_value->empty()) return parse_vendor(*flag_value, "--dds");
  return default_vendor();
}

Vendor vendor_from_args(int argc, char** argv) {
  for (int i = 1; i < argc; ++i) {
    if (std::strcmp(argv[i], "--dds") == 0) {
      if (i + 1 >= argc) fail("--dds needs a value (fastdds or cyclonedds)");
      return parse_vendor(argv[i + 1], "--dds");
    }
    if (std::strncmp(argv[i], "--dds=", 6) == 0) return parse_vendor(argv[i] + 6, "--dds");
  }
  return default_vendor();
}

}  // namespace fdp::transport
