#pragma once
// A warning a peer can trigger at will (a malformed request, a forged reply, a refused result)
// is logged at most `burst` times per second per call site: a flood of bad messages would
// otherwise write a line each, to a terminal or a launcher's log file, as fast as they come. The
// counters in each process's statistics keep the full count; the next line that is written says
// how many were left out.
#include <chrono>
#include <cstdint>
#include <mutex>
#include <optional>
#include <string>

namespace fdp::log {

class Limit {
 public:
  using Clock = std::chrono::steady_clock;
  explicit Limit(int burst = 10) : burst_(burst) {}

  // nullopt: leave this line out. Otherwise the number left out since the last line written.
  std::optional<uint64_t> admit(Clock::time_point now = Clock::now()) {
    std::lock_guard<std::mutex> lock(mutex_);
    if (now - window_ >= std::chrono::seconds(1)) {
      window_ = now;
      written_ = 0;
    }
    if (written_ >= burst_) {
      ++left_out_;
      return std::nullopt;
    }
    ++written_;
    const uint64_t n = left_out_;
    left_out_ = 0;
    return n;
  }

 private:
  const int burst_;
  std::mutex mutex_;
  Clock::time_point window_{};
  int written_ = 0;
  uint64_t left_out_ = 0;
};

// " (N like it left out)" for a count from Limit::admit, "" for none.
inline std::string left_out(uint64_t n) {
  return n == 0 ? std::string() : " (" + std::to_string(n) + " like it left out)";
}

}  // namespace fdp::log
