// bounded::make_room: the map never holds more than its capacity once a key is added, and what
// goes is what was used least recently.
#include "common/bounded.h"

#include <gtest/gtest.h>

#include <map>
#include <string>

namespace fdp {
namespace {

TEST(bounded, make_room_drops_the_least_recently_used_until_one_more_fits) {
  std::map<std::string, int> m;  // value: time of last use
  const auto used = [](int t) { return t; };
  for (int t = 0; t < 10; ++t) {
    const std::string key = "k" + std::to_string(t);
    bounded::make_room(m, 4, used);
    m[key] = t;
    EXPECT_LE(m.size(), 4u);
  }
  EXPECT_EQ(m.size(), 4u);
  EXPECT_EQ(m.count("k5"), 0u);
  for (const char* k : {"k6", "k7", "k8", "k9"}) EXPECT_EQ(m.count(k), 1u) << k;
  m["k6"] = 20;  // used again: now the newest
  bounded::make_room(m, 4, used);
  EXPECT_EQ(m.size(), 3u);
  EXPECT_EQ(m.count("k7"), 0u);
  EXPECT_EQ(m.count("k6"), 1u);
  // A map already above capacity (say, the capacity shrank) is brought to capacity - 1.
  bounded::make_room(m, 1, used);
  EXPECT_TRUE(m.empty());
  bounded::make_room(m, 0, used);  // nothing to drop: no error
  EXPECT_TRUE(m.empty());
}

}  // namespace
}  // namespace fdp
