#include "common/process_info.h"

#include <unistd.h>

#include <fstream>
#include <iterator>
#include <sstream>

namespace fdp::process {
namespace {

int64_t status_kib(const std::string& key, const std::string& file = "/proc/self/status") {
  std::ifstream in(file);
  std::string line;
  while (std::getline(in, line)) {
    if (line.compare(0, key.size(), key) == 0 && line.size() > key.size() &&
        line[key.size()] == ':') {
      std::istringstream fields(line.substr(key.size() + 1));
      int64_t kib = 0;
      fields >> kib;
      return kib;
    }
  }
  return 0;
}

}  // namespace

int64_t peak_rss_bytes() { return status_kib("VmHWM") * 1024; }
int64_t current_rss_bytes() { return status_kib("VmRSS") * 1024; }
int64_t current_rss_bytes(int pid) {
  return status_kib("VmRSS", "/proc/" + std::to_string(pid) + "/status") * 1024;
}

State state_of(int pid) {
  std::ifstream in("/proc/" + std::to_string(pid) + "/stat");
  std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  const auto close = text.rfind(')');
  State s;
  if (close == std::string::npos) return s;
  std::istringstream rest(text.substr(close + 1));
  rest >> s.state >> s.parent;
  return s;
}

std::string hostname() {
  char name[256] = {};
  if (gethostname(name, sizeof(name) - 1) != 0) return "unknown";
  return name;
}

uint32_t pid() { return static_cast<uint32_t>(getpid()); }

std::string make_id(const std::string& role) {
  return role + "-" + hostname() + "-" + std::to_string(pid());
}

}  // namespace fdp::process
