#pragma once
// One progress display for every long job (collect, train, adapt, evaluate in process and
// across workers): on a terminal, a bar redrawn in place (at most every 100 ms); anywhere else
// (a log file, a pipe) a plain line at each tenth of the work or every 30 s, with no carriage
// returns. Log lines (common/log.h) never land inside a bar: the log sink takes the bar off the
// screen, writes its line and draws the bar again below it.
//
//   fdp::Progress bar("train", steps);
//   bar.update(step, fmt::format("loss {:.4f}", loss));   // thread-safe
//
// FDP_PROGRESS=bar|lines|off overrides the choice (default: bar on a terminal, else lines).
#include <chrono>
#include <cstdint>
#include <mutex>
#include <string>

namespace fdp {

class Progress {
 public:
  enum class Mode { kBar, kLines, kOff };
  // `first`: where a resumed job starts (the time left is estimated from the work since).
  Progress(std::string label, int64_t total, int64_t first = 0, Mode mode = default_mode());
  ~Progress();  // the last state, on its own line
  Progress(const Progress&) = delete;
  Progress& operator=(const Progress&) = delete;

  void update(int64_t done, const std::string& detail = "");
  // How stderr is shown now (FDP_PROGRESS, else whether stderr is a terminal).
  static Mode default_mode();
  // The text of one display: "label [####......] 3/10 30% detail, 12 s left".
  static std::string render(const std::string& label, int64_t done, int64_t total,
                            const std::string& detail, double seconds_left, bool bar);

 private:
  void show(bool final);
  std::string label_;
  int64_t total_, first_, done_;
  Mode mode_;
  std::string detail_;
  std::chrono::steady_clock::time_point start_, last_shown_;
  int64_t last_shown_done_ = -1;
  bool finished_ = false;
  std::mutex mu_;
};

namespace progress_detail {
// For the log sink: takes the bar off the terminal before a log line, draws it again after.
void before_log_line();
void after_log_line();
}  // namespace progress_detail

}  // namespace fdp
