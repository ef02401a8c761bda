#include "common/log.h"

#include <spdlog/sinks/base_sink.h>
#include <spdlog/sinks/stdout_color_sinks.h>

#include <cstdlib>
#include <mutex>

#include "common/progress.h"

namespace fdp::log {
namespace {

std::mutex& registry_mutex() {
  static std::mutex m;
  return m;
}

// stderr, with any progress bar taken off the screen while a line is written (common/progress.h).
class BarAwareSink : public spdlog::sinks::base_sink<std::mutex> {
 protected:
  void sink_it_(const spdlog::details::log_msg& msg) override {
    progress_detail::before_log_line();
    inner_->log(msg);
    inner_->flush();
    progress_detail::after_log_line();
  }
  void flush_() override { inner_->flush(); }
  void set_pattern_(const std::string& pattern) override { inner_->set_pattern(pattern); }
  void set_formatter_(std::unique_ptr<spdlog::formatter> f) override {
    inner_->set_formatter(std::move(f));
  }

 private:
  std::shared_ptr<spdlog::sinks::sink> inner_ =
      std::make_shared<spdlog::sinks::stderr_color_sink_st>();
};

std::shared_ptr<spdlog::sinks::sink> shared_sink() {
  static auto sink = std::make_shared<BarAwareSink>();
  return sink;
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
  auto logger = std::make_shared<spdlog::logger>(name, shared_sink());
  spdlog::register_logger(logger);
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
