// Percentiles: linear interpolation between order statistics (numpy's default), checked against
// values worked out by hand.
#include "common/stats.h"

#include <gtest/gtest.h>

namespace fdp::stats {
namespace {

TEST(Stats, PercentilesInterpolateBetweenOrderStatistics) {
  const std::vector<double> v = {7, 1, 3, 5};  // sorted 1 3 5 7, ranks 0..3
  EXPECT_DOUBLE_EQ(median(v), 4);              // rank 1.5: (3 + 5) / 2
  EXPECT_DOUBLE_EQ(percentile(v, 0), 1);
  EXPECT_DOUBLE_EQ(percentile(v, 1), 7);
  EXPECT_DOUBLE_EQ(percentile(v, 0.9), 6.4);   // rank 2.7: 5 + 0.7 * 2
  EXPECT_DOUBLE_EQ(percentile(v, 0.25), 2.5);  // rank 0.75: 1 + 0.75 * 2
  EXPECT_DOUBLE_EQ(median({2, 9, 4}), 4);
  EXPECT_DOUBLE_EQ(median({5}), 5);
  EXPECT_DOUBLE_EQ(median({}), 0);
  EXPECT_DOUBLE_EQ(percentile(v, 2), 7);  // clamped
  EXPECT_EQ(v, (std::vector<double>{7, 1, 3, 5}));
  // Ties and a long run: p99 of 0..100 is 99.
  std::vector<double> r;
  for (int i = 100; i >= 0; --i) r.push_back(i);
  EXPECT_DOUBLE_EQ(percentile(r, 0.99), 99);
  EXPECT_DOUBLE_EQ(percentile({1, 1, 1, 2}, 0.5), 1);
}

TEST(Stats, RecentSamplesKeepTheLastWindow) {
  RecentSamples s(3);
  for (double x : {100.0, 1.0, 2.0, 3.0}) s.add(x);  // 100 leaves the window
  EXPECT_EQ(s.count(), 4u);
  EXPECT_DOUBLE_EQ(s.percentile(1), 3);
  EXPECT_DOUBLE_EQ(s.percentile(0.5), 2);
}

}  // namespace
}  // namespace fdp::stats
