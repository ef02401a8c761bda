#include "deploy/launcher/binaries.h"

#include <unistd.h>

#include <cstdlib>
#include <map>
#include <sstream>

#include "common/error.h"

namespace fdp::launch {
namespace {

bool executable(const std::string& path) { return access(path.c_str(), X_OK) == 0; }

std::string dirname_of(const std::string& path) {
  const auto slash = path.find_last_of('/');
  if (slash == std::string::npos) return ".";
  return slash == 0 ? "/" : path.substr(0, slash);
}

std::string self_path(const BinaryLookup& lookup) {
  if (!lookup.self_exe.empty()) return lookup.self_exe;
  char buf[4096];
  const ssize_t n = readlink("/proc/self/exe", buf, sizeof buf - 1);
  return n > 0 ? std::string(buf, static_cast<size_t>(n)) : std::string();
}

}  // namespace

std::optional<std::string> find_binary(const std::string& binary, const BinaryLookup& lookup,
                                       std::vector<std::string>* tried) {
  std::vector<std::string> candidates;
  if (binary.find('/') != std::string::npos) {
    candidates.push_back(binary);
  } else {
    if (!lookup.bin_dir.empty()) candidates.push_back(lookup.bin_dir + "/" + binary);
    if (const std::string self = self_path(lookup); !self.empty()) {
      const std::string dir = dirname_of(self);
      candidates.push_back(dir + "/" + binary);
      // The folders of the fdp executables in a build tree (one folder per component).
      static const std::map<std::string, std::string> kFolders = {{"fdp_actor", "actor"},
                                                                  {"fdp_router", "router_service"},
                                                                  {"fdp_sim", "sim_worker"},
                                                                  {"fdp_learner", "learner"}};
      if (auto it = kFolders.find(binary); it != kFolders.end())
        candidates.push_back(dirname_of(dirname_of(dir)) + "/" + it->second + "/" + binary);
    }
    if (const char* path = std::getenv("PATH")) {
      std::stringstream ss(path);
      std::string dir;
      while (std::getline(ss, dir, ':')) {
        if (!dir.empty()) candidates.push_back(dir + "/" + binary);
      }
    }
  }
  for (const auto& c : candidates) {
    if (tried) tried->push_back(c);
    if (executable(c)) return c;
  }
  return std::nullopt;
}

std::string resolve_binary(const std::string& binary, const BinaryLookup& lookup,
                           const std::string& label) {
  std::vector<std::string> tried;
  if (auto found = find_binary(binary, lookup, &tried)) return *found;
  std::string places;
  for (const auto& t : tried) places += (places.empty() ? "" : ", ") + t;
  fail("{}: no executable '{}' (looked at: {}); build it, or pass --bin-dir or a binary path",
       label, binary, places);
}

}  // namespace fdp::launch
