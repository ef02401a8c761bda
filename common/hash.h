#pragma once
#include <cstdint>
#include <string_view>

namespace fdp {

// FNV-1a 64-bit: content hashes of checkpoint modules and streamed parameters, architecture
// hashes.
inline uint64_t fnv1a64(std::string_view bytes, uint64_t h = 1469598103934665603ull) {
  for (unsigned char c : bytes) {
    h ^= c;
    h *= 1099511628211ull;
  }
  return h;
}

}  // namespace fdp
