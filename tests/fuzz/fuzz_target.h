#pragma once
// A fuzz target is a libFuzzer entry point plus the seed inputs it starts from. Built with
// FDP_FUZZ=ON (clang, tests/fuzz/run.sh) it is a libFuzzer binary; in the default build the same
// target links replay_main.cc and ctest runs it over its committed corpus (tests/fuzz/corpus/),
// which holds the seeds and every crasher found, so a fixed bug stays fixed.
//
// Contract of every target: hostile bytes may be refused with fdp::Error (a named error), and
// nothing else may happen: no other exception, crash, hang, leak or unbounded allocation.
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size);

namespace fdp::fuzz {
// Valid (or nearly valid) inputs to start from; replay_main --write-seeds DIR writes them.
std::vector<std::string> seeds();

// Reads little pieces off the fuzz input; past its end everything is zero. Call each read in
// its own statement: argument evaluation order differs between compilers, and a crasher found
// under clang must take the same path when replayed under gcc.
struct Bytes {
  const uint8_t* p;
  size_t n;
  uint8_t byte() {
    if (n == 0) return 0;
    --n;
    return *p++;
  }
  uint64_t wide(int bytes) {  // big-endian
    uint64_t v = 0;
    for (int i = 0; i < bytes; ++i) v = v << 8 | byte();
    return v;
  }
  std::string text(size_t max) {  // a length byte, then up to `max` bytes
    std::string s;
    for (size_t len = byte() % (max + 1); len > 0 && n > 0; --len) s.push_back(char(byte()));
    return s;
  }
  float value() {  // any bit pattern: NaNs and infinities included
    const auto bits = static_cast<uint32_t>(wide(4));
    float f;
    std::memcpy(&f, &bits, sizeof f);
    return f;
  }
};

// An invariant of the target: broken, it aborts, which libFuzzer reports as a crash.
inline void require(bool ok, const char* target, const char* what) {
  if (!ok) {
    std::fprintf(stderr, "%s: invariant broken: %s\n", target, what);
    std::abort();
  }
}
}  // namespace fdp::fuzz
