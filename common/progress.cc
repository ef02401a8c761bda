#include "common/progress.h"

#include <fmt/format.h>
#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <cstring>

namespace fdp {
namespace {

// The bar on screen now (one at a time: the last one shown), guarded with the output.
struct Screen {
  std::mutex mu;
  std::string bar;  // drawn, without a newline; empty: none
};
Screen& screen() {
  static Screen s;
  return s;
}

void draw(const std::string& text) {  // under screen().mu
  std::fprintf(stderr, "\r\033[K%s", text.c_str());
  std::fflush(stderr);
}

}  // namespace

namespace progress_detail {
void before_log_line() {
  auto& s = screen();
  s.mu.lock();
  if (!s.bar.empty()) {
    std::fputs("\r\033[K", stderr);
    std::fflush(stderr);
  }
}
void after_log_line() {
  auto& s = screen();
  if (!s.bar.empty()) draw(s.bar);
  s.mu.unlock();
}
}  // namespace progress_detail

Progress::Mode Progress::default_mode() {
  if (const char* env = std::getenv("FDP_PROGRESS")) {
    if (std::strcmp(env, "bar") == 0) return Mode::kBar;
    if (std::strcmp(env, "lines") == 0) return Mode::kLines;
    if (std::strcmp(env, "off") == 0) return Mode::kOff;
  }
  return isatty(STDERR_FILENO) ? Mode::kBar : Mode::kLines;
}

Progress::Progress(std::string label, int64_t total, int64_t first, Mode mode)
    : label_(std::move(label)),
      total_(std::max<int64_t>(total, 0)),
      first_(std::clamp<int64_t>(first, 0, std::max<int64_t>(total, 0))),
      done_(first_),
      mode_(mode),
      start_(std::chrono::steady_clock::now()),
      last_shown_(start_) {}

Progress::~Progress() {
  std::lock_guard<std::mutex> lock(mu_);
  if (!finished_ && done_ > first_) show(true);
}

std::string Progress::render(const std::string& label, int64_t done, int64_t total,
                             const std::string& detail, double seconds_left, bool bar) {
  const double frac = total > 0 ? std::min(1.0, double(done) / double(total)) : 1.0;
  std::string out = label;
  if (bar) {
    constexpr int kWidth = 30;
    const int filled = static_cast<int>(frac * kWidth);
    out += " [" + std::string(filled, '#') + std::string(kWidth - filled, '.') + "]";
  } else {
    out += ":";
  }
  out += fmt::format(" {}/{} {:.0f}%", done, total, 100 * frac);
  if (!detail.empty()) out += " " + detail;
  if (done < total && seconds_left >= 0) out += fmt::format(", {:.0f} s left", seconds_left);
  return out;
}

void Progress::update(int64_t done, const std::string& detail) {
  std::lock_guard<std::mutex> lock(mu_);
  if (finished_) return;
  done_ = std::min(std::max<int64_t>(done, 0), total_);
  detail_ = detail;
  const auto now = std::chrono::steady_clock::now();
  const double since = std::chrono::duration<double>(now - last_shown_).count();
  const bool final = done_ >= total_;
  bool due = final;
  if (mode_ == Mode::kBar) due = due || since >= 0.1 || last_shown_done_ < 0;
  if (mode_ == Mode::kLines)
    due = due || since >= 30 ||
          (done_ - std::max(last_shown_done_, first_)) * 10 >= std::max<int64_t>(total_, 1);
  if (due) show(final);
}

void Progress::show(bool final) {  // under mu_
  if (mode_ == Mode::kOff) return;
  const auto now = std::chrono::steady_clock::now();
  const double elapsed = std::chrono::duration<double>(now - start_).count();
  const double left =
      done_ > first_ ? elapsed * double(total_ - done_) / double(done_ - first_) : -1;
  const std::string text = render(label_, done_, total_, detail_, left, mode_ == Mode::kBar);
  auto& s = screen();
  std::lock_guard<std::mutex> lock(s.mu);
  if (mode_ == Mode::kBar) {
    draw(text);
    s.bar = final ? "" : text;
    if (final) std::fputc('\n', stderr);
  } else {
    std::fprintf(stderr, "%s\n", text.c_str());
  }
  std::fflush(stderr);
  last_shown_ = now;
  last_shown_done_ = done_;
  finished_ = final;
}

}  // namespace fdp
