// log::Limit: at most `burst` lines per second, and the next line written says how many were
// left out. Times are passed in, so the test does not depend on the clock.
#include "common/log_limit.h"

#include <gtest/gtest.h>

namespace fdp {
namespace {

using namespace std::chrono_literals;

TEST(log_limit, a_flood_writes_burst_lines_a_second_and_counts_the_rest) {
  log::Limit limit(3);
  const auto t0 = log::Limit::Clock::time_point{} + 100s;
  for (int i = 0; i < 3; ++i) {
    auto n = limit.admit(t0 + i * 1ms);
    ASSERT_TRUE(n) << i;
    EXPECT_EQ(*n, 0u);
  }
  for (int i = 0; i < 1000; ++i) EXPECT_FALSE(limit.admit(t0 + 10ms + i * 100us)) << i;
  // The next second: the first line carries the count, the next ones none.
  auto first = limit.admit(t0 + 1s);
  ASSERT_TRUE(first);
  EXPECT_EQ(*first, 1000u);
  EXPECT_EQ(log::left_out(*first), " (1000 like it left out)");
  auto second = limit.admit(t0 + 1s + 1ms);
  ASSERT_TRUE(second);
  EXPECT_EQ(*second, 0u);
  EXPECT_EQ(log::left_out(*second), "");
}

}  // namespace
}  // namespace fdp
