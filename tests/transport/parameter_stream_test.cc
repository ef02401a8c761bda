// ChunkAssembler (transport/parameter_stream.h) against hostile and broken chunk headers: bounds
// checked before anything is allocated, and only versions the receiver accepted block older ones.
#include <gtest/gtest.h>

#include <string>

#include "transport/parameter_stream.h"

namespace fdp::transport {
namespace {

std::string bytes_of(size_t n) {
  std::string s(n, '\0');
  for (size_t i = 0; i < n; ++i) s[i] = static_cast<char>(i * 31 + 7);
  return s;
}

TEST(ChunkAssembler, ReassemblesAVersionSplitIntoChunks) {
  const auto bytes = bytes_of(1000);
  auto chunks = make_chunks("router", -1, 3, bytes, 300);
  ASSERT_EQ(chunks.size(), 4u);
  ChunkAssembler a;
  std::string error;
  for (size_t i = 0; i + 1 < chunks.size(); ++i) EXPECT_FALSE(a.add(chunks[i], &error));
  auto m = a.add(chunks.back(), &error);
  ASSERT_TRUE(m) << error;
  EXPECT_EQ(m->bytes, bytes);
  EXPECT_EQ(m->version, 3u);
  EXPECT_EQ(a.pending(), 0u);
}

TEST(ChunkAssembler, AbsurdCountsAndSizesAreRefusedBeforeAllocating) {
  ChunkAssembler a;
  std::string error;
  auto c = make_chunks("router", -1, 1, bytes_of(10), 10).at(0);
  c.chunk_count = 4000000000u;  // would be 4e9 slots
  EXPECT_FALSE(a.add(c, &error));
  EXPECT_NE(error.find("4000000000 chunks announced"), std::string::npos) << error;
  EXPECT_EQ(a.pending(), 0u);

  c = make_chunks("router", -1, 1, bytes_of(10), 10).at(0);
  c.total_bytes = uint64_t(1) << 40;
  EXPECT_FALSE(a.add(c, &error));
  EXPECT_NE(error.find("1099511627776 bytes announced"), std::string::npos) << error;
  EXPECT_EQ(a.pending(), 0u);

  // One chunk larger than the whole it belongs to.
  c = make_chunks("router", -1, 1, bytes_of(10), 5).at(0);
  c.data.resize(50);
  EXPECT_FALSE(a.add(c, &error));
  EXPECT_NE(error.find("holds 50 bytes"), std::string::npos) << error;
  EXPECT_EQ(a.pending(), 0u);
}

TEST(ChunkAssembler, ChunksThatTogetherExceedTheAnnouncedSizeDiscardTheVersion) {
  ChunkAssembler a;
  std::string error;
  auto chunks = make_chunks("encoder", -1, 2, bytes_of(100), 40);  // 40 + 40 + 20
  ASSERT_EQ(chunks.size(), 3u);
  chunks[1].data.resize(70);  // each chunk fits the total, together they do not
  EXPECT_FALSE(a.add(chunks[0], &error));
  EXPECT_FALSE(a.add(chunks[1], &error));
  EXPECT_NE(error.find("more than the 100 bytes announced"), std::string::npos) << error;
  EXPECT_EQ(a.pending(), 0u) << "the version was not discarded";
}

TEST(ChunkAssembler, ARefusedVersionDoesNotLockOutLaterOnes) {
  ChunkAssembler a;
  std::string error;
  // Version 900 assembles (size and hash fine) but the receiver refuses it (say, wrong shapes):
  // it never calls accepted(), so version 5 still gets through.
  ASSERT_TRUE(a.add(make_chunks("router", -1, 900, bytes_of(20)).at(0), &error)) << error;
  auto five = a.add(make_chunks("router", -1, 5, bytes_of(30)).at(0), &error);
  ASSERT_TRUE(five) << error;
  a.accepted("router", 5);
  // Accepted versions do block older and equal ones, per module.
  EXPECT_FALSE(a.add(make_chunks("router", -1, 5, bytes_of(30)).at(0), &error));
  EXPECT_NE(error.find("not newer than the accepted version 5"), std::string::npos) << error;
  EXPECT_FALSE(a.add(make_chunks("router", -1, 4, bytes_of(30)).at(0), &error));
  EXPECT_TRUE(a.add(make_chunks("router", -1, 6, bytes_of(30)).at(0), &error)) << error;
  EXPECT_TRUE(a.add(make_chunks("encoder", -1, 1, bytes_of(30)).at(0), &error)) << error;
}

TEST(ChunkAssembler, CorruptBytesAreRefusedByHash) {
  ChunkAssembler a;
  std::string error;
  auto c = make_chunks("router", -1, 1, bytes_of(64)).at(0);
  c.data[10] ^= 1;
  EXPECT_FALSE(a.add(c, &error));
  EXPECT_NE(error.find("corrupt"), std::string::npos) << error;
}

}  // namespace
}  // namespace fdp::transport
