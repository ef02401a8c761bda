#pragma once
// Where an instance's executable is. A binary with a '/' is a path (relative to the working
// directory); a bare name is looked up in order in --bin-dir, the launcher's own directory (an
// install), the fdp build tree that holds the launcher (<build>/actor/fdp_actor, ...:
// fdp_launch is <build>/deploy/launcher/fdp_launch), then PATH.
#include <optional>
#include <string>
#include <vector>

namespace fdp::launch {

struct BinaryLookup {
  std::string bin_dir;   // --bin-dir; empty: none
  std::string self_exe;  // the launcher's path; empty: /proc/self/exe
};

// The executable's path, or nullopt; `tried` (if given) receives every place looked at.
std::optional<std::string> find_binary(const std::string& binary, const BinaryLookup& lookup,
                                       std::vector<std::string>* tried = nullptr);

// The same, throwing fdp::InputError that names `label` and the places looked at.
std::string resolve_binary(const std::string& binary, const BinaryLookup& lookup,
                           const std::string& label);

}  // namespace fdp::launch
