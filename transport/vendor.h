#pragma once
// Which DDS implementation a process uses, chosen at run time:
//   --dds fastdds|cyclonedds   (flag), else env FDP_DDS, else fastdds.
#include <optional>
#include <string>
#include <string_view>

namespace fdp::transport {

enum class Vendor { kFastDds, kCycloneDds };

// "fastdds" / "cyclonedds".
const char* to_string(Vendor vendor);

// Parses "fastdds" | "cyclonedds" (also "fast", "cyclone"); throws fdp::InputError naming
// `where` (e.g. "--dds", "FDP_DDS") and the accepted values otherwise.
Vendor parse_vendor(std::string_view text, std::string_view where = "--dds");

// FDP_DDS if set (validated), else Vendor::kFastDds.
Vendor default_vendor();

// The flag value if given, else default_vendor(). For CLI11 users: keep a std::string flag and
// pass it here (empty = not given).
Vendor resolve_vendor(const std::optional<std::string>& flag_value);

// Scans argv for "--dds V" or "--dds=V" (for mains without an argument parser); falls back
// to default_vendor(). Does not modify argv.
Vendor vendor_from_args(int argc, char** argv);

}  // namespace fdp::transport
