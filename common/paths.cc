#include "common/paths.h"

#include <cstdlib>
#include <filesystem>
#include <system_error>

namespace fdp::paths {

std::string executable_dir() {
  std::error_code ec;
  const auto exe = std::filesystem::read_symlink("/proc/self/exe", ec);
  return ec ? std::string() : exe.parent_path().string();
}

std::string data_dir(const char* env, const std::string& name, const std::string& source_tree) {
  if (const char* v = env ? std::getenv(env) : nullptr; v && *v) return v;
  if (const auto dir = executable_dir(); !dir.empty()) {
    const auto installed = std::filesystem::path(dir).parent_path() / "share" / "fdp" / name;
    std::error_code ec;
    if (std::filesystem::is_directory(installed, ec)) return installed.lexically_normal().string();
  }
  return source_tree;
}

}  // namespace fdp::paths
