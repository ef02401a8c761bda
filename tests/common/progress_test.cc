// The progress display: plain throttled lines off a terminal (no carriage returns), a bar
// redrawn in place on one, and log lines that never land inside the bar.
#include "common/progress.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <string>

#include "common/log.h"

namespace fdp {
namespace {

using testing::internal::CaptureStderr;
using testing::internal::GetCapturedStderr;

size_t count(const std::string& s, const std::string& what) {
  size_t n = 0;
  for (size_t at = s.find(what); at != std::string::npos; at = s.find(what, at + what.size())) ++n;
  return n;
}

TEST(Progress, RendersLabelCountPercentDetailAndTimeLeft) {
  EXPECT_EQ(Progress::render("train", 3, 10, "loss 0.5", 7, false),
            "train: 3/10 30% loss 0.5, 7 s left");
  EXPECT_EQ(Progress::render("eval", 10, 10, "", 0, false), "eval: 10/10 100%");
  EXPECT_EQ(Progress::render("c", 5, 10, "", -1, true),
            "c [###############...............] 5/10 50%");
}

TEST(Progress, OffATerminalItWritesATenthAtATimeAndNoCarriageReturns) {
  CaptureStderr();
  {
    Progress p("collect reach", 100, 0, Progress::Mode::kLines);
    for (int i = 1; i <= 100; ++i) p.update(i, "demos");
  }
  const auto out = GetCapturedStderr();
  EXPECT_EQ(out.find('\r'), std::string::npos) << out;
  EXPECT_EQ(count(out, "\n"), 10u) << out;  // at 10, 20, ..., 100 (the last once)
  EXPECT_NE(out.find("collect reach: 10/100 10% demos"), std::string::npos) << out;
  EXPECT_NE(out.find("collect reach: 100/100 100% demos\n"), std::string::npos) << out;
}

TEST(Progress, AResumedJobCountsFromWhereItStarted) {
  CaptureStderr();
  {
    Progress p("train", 1000, 900, Progress::Mode::kLines);
    p.update(901);
  }
  const auto out = GetCapturedStderr();
  // Nothing due at 901 (a tenth of 1000 is 100 steps); the destructor shows the last state.
  EXPECT_EQ(count(out, "\n"), 1u) << out;
  EXPECT_NE(out.find("train: 901/1000 90%"), std::string::npos) << out;
}

TEST(Progress, OnATerminalLogLinesGoAboveTheBar) {
  auto log = log::get("progress_test");
  CaptureStderr();
  {
    Progress p("eval", 4, 0, Progress::Mode::kBar);
    p.update(1);
    log->warn("a message");
    p.update(4);
  }
  const auto out = GetCapturedStderr();
  // The bar is erased ("\r\033[K") before the log line, which starts a line of its own, and is
  // drawn again after it.
  const auto msg = out.find("a message");
  ASSERT_NE(msg, std::string::npos) << out;
  const auto line_start = out.rfind('\n', msg) == std::string::npos ? 0 : out.rfind('\n', msg) + 1;
  const auto erase = out.rfind("\r\033[K", msg);
  ASSERT_NE(erase, std::string::npos) << out;
  EXPECT_GE(erase + 4, line_start);
  EXPECT_NE(out.find("eval [", msg), std::string::npos) << out;  // drawn again below it
  EXPECT_NE(out.find("4/4 100%\n"), std::string::npos) << out;
  EXPECT_EQ(out.back(), '\n');
}

}  // namespace
}  // namespace fdp
