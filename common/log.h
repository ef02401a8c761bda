#pragma once
// Named loggers, one per component ("policy", "sim", "router", ...). Level from FDP_LOG_LEVEL
// (trace|debug|info|warn|error|off, default info). Diagnostics never go to std::cout.
#include <spdlog/spdlog.h>

#include <memory>
#include <string>

namespace fdp::log {

// Returns the logger with this name, creating it (stderr, shared format) on first use.
std::shared_ptr<spdlog::logger> get(const std::string& name);

// Sets the level of every fdp logger, present and future.
void set_level(spdlog::level::level_enum level);

}  // namespace fdp::log
