#include "common/log.h"

#include <spdlog/sinks/stdout_color_sinks.h>

#include <cstdlib>
#include <mutex>

namespace fdp::log {
namespace {

std::mutex& registry_mutex() {
  static std::mutex m;
  return m;
}

spdlog::level::level_enum& current_level() {
  static spdlog::level::level_enum level = [] {
    const char* env = std::getenv("FDP_LOG_LEVEL");
    return env ? spdlog::level::from_str(env) : spdlog::level::info;
  }();
  return level;
}

}  // namespace

std::shared_ptr<spdlog::logger> get(const std::string& name) {
  std::lock_guard<std::mutex> lock(registry_mutex());
  if (auto existing = spdlog::get(name)) return existing;
  auto logger = spdlog::stderr_color_mt(name);
  logger->set_pattern("[%H:%M:%S.%e] [%n] [%^%l%$] %v");
  logger->set_level(current_level());
  return logger;
}

void set_level(spdlog::level::level_enum level) {
  std::lock_guard<std::mutex> lock(registry_mutex());
  current_level() = level;
  spdlog::apply_all([level](std::shared_ptr<spdlog::logger> l) { l->set_level(level); });
}

}  // namespace fdp::log
