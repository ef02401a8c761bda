// Resident-set readings: another process's (by pid) agree with this process's own, and a
// process that is gone reads 0.
#include "common/process_info.h"

#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <vector>

namespace fdp::process {
namespace {

TEST(ProcessInfo, ResidentSetByPidMatchesOurOwn) {
  std::vector<char> touched(64 << 20, 1);  // 64 MiB resident, so the reading is far from 0
  const int64_t own = current_rss_bytes();
  const int64_t by_pid = current_rss_bytes(static_cast<int>(getpid()));
  EXPECT_GT(own, int64_t{64} << 20);
  EXPECT_NEAR(static_cast<double>(by_pid), static_cast<double>(own), 8.0 * (1 << 20));
  EXPECT_LE(own, peak_rss_bytes());
  EXPECT_EQ(touched[touched.size() / 2], 1);
}

TEST(ProcessInfo, AProcessThatIsGoneReadsZero) {
  const pid_t child = fork();
  ASSERT_GE(child, 0);
  if (child == 0) _exit(0);
  int status = 0;
  ASSERT_EQ(waitpid(child, &status, 0), child);  // reaped: /proc/PID is gone
  EXPECT_EQ(current_rss_bytes(static_cast<int>(child)), 0);
}

}  // namespace
}  // namespace fdp::process
